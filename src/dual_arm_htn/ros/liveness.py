"""Whether ROS nodes live, asked of each node's own XML-RPC server (a node killed stays registered
with the master until another one takes its name, so the master cannot tell).

:class:`RobotWatch` watches the nodes behind the robot's interfaces: the driver is the robot, and no
restart can mend its death, so the run that depends on it must end at once.
"""

from __future__ import annotations

import xmlrpc.client
from typing import Dict, List, Optional

import rosgraph
import rospy

#: Wall seconds an XML-RPC liveness question to a node may take.
PING_TIMEOUT_S = 1.0


def node_alive(name: str, caller: Optional[str] = None) -> Optional[bool]:
    """Whether the node ``name`` lives: False when its XML-RPC server refuses the connection (its
    process is gone: a node killed stays registered), None when the master does not know it, True
    otherwise (a server too busy to answer within :data:`PING_TIMEOUT_S` is alive).

    :param caller: the asking node's name (default: this node's).
    """
    known, pid, refused = _ping(name, caller)
    return (not refused) if known else None


def node_pid(name: str, caller: Optional[str] = None) -> Optional[int]:
    """The PID of the node ``name`` from its own XML-RPC server (``getPid``), None when the master
    does not know it or it does not answer within :data:`PING_TIMEOUT_S`."""
    return _ping(name, caller)[1]


def _ping(name: str, caller: Optional[str]):
    """(the master knows the node, its PID or None, its server refused the connection)."""
    caller = caller or rospy.get_name()
    try:
        uri = rosgraph.Master(caller).lookupNode(name)
    except (rosgraph.MasterError, OSError):
        return False, None, False
    try:
        code, _, pid = xmlrpc.client.ServerProxy(uri, transport=_Transport()).getPid(caller)
    except ConnectionRefusedError:
        return True, None, True
    except (OSError, xmlrpc.client.Error):
        return True, None, False
    return True, (int(pid) if code == 1 else None), False


class _Transport(xmlrpc.client.Transport):
    """XML-RPC over HTTP with a socket timeout (xmlrpc.client has none, and the process-wide
    default would change every other thread's sockets too)."""

    def make_connection(self, host):
        conn = super().make_connection(host)
        conn.timeout = PING_TIMEOUT_S
        return conn


class RobotWatch:
    """The nodes behind the robot's interfaces (the publishers of ``joint_states`` and of each
    action's status: in simulation the driver), asked in turn whether they live.

    :param robot: the robot client whose interfaces are watched (after its ``wait_ready``).
    """

    def __init__(self, robot):
        topics = {rospy.resolve_name("joint_states"): "joint_states"}
        for action in (*robot.controllers.values(), robot.gripper_action):
            topics[f"{action.name}/status"] = action.name
        pubs, _, _ = rosgraph.Master(rospy.get_name()).getSystemState()
        #: node name -> the interfaces it provides.
        self.nodes: Dict[str, List[str]] = {}
        for topic, nodes in pubs:
            if topic in topics:
                for node in nodes:
                    self.nodes.setdefault(node, []).append(topics[topic])

    def dead(self) -> str:
        """Why the robot is gone ("<node> died ...") or "" while every node of it answers."""
        for node, provides in self.nodes.items():
            if node_alive(node) is not True:
                return f"{node} died: the robot is gone (it provided {', '.join(provides)})"
        return ""
