"""How the WAM driver publishes while the simulation runs: in its own thread, without hearing
itself (:mod:`dual_arm_htn.ros.wam_driver_node`).

Every message a rospy thread wakes up for takes the interpreter lock from the simulation, so the
small messages of a motion (``/clock``, ``joint_states``) go out synchronously and the driver does
not subscribe to the ``/clock`` it publishes.
"""

from __future__ import annotations

import warnings
import weakref

import rospy
from rospy.impl import simtime


class DirectPublisher:
    """A rospy publisher that writes in the caller's thread (``queue_size=None``; rospy's warning
    that this is deliberate is silenced): a queued publisher wakes a writer thread per message and
    subscriber, and every wake-up takes the interpreter lock from the simulation.

    A subscriber that stopped reading (a process paused, ``rostopic echo`` into a full pipe) would
    block this thread once its socket buffer is full: each connection's socket gets a send
    timeout, after which rospy drops that connection and the subscriber may connect again.
    """

    def __init__(self, topic: str, msg_type, send_timeout: float, latch: bool = False):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SyntaxWarning)
            self._pub = rospy.Publisher(topic, msg_type, queue_size=None, latch=latch)
        self._timeout = send_timeout
        self._guarded: "weakref.WeakSet" = weakref.WeakSet()

    def publish(self, msg) -> None:
        for conn in self._pub.impl.connections:
            if conn not in self._guarded:
                sock = getattr(conn, "socket", None)
                if sock is not None:
                    sock.settimeout(self._timeout)
                    self._guarded.add(conn)
        self._pub.publish(msg)


def stop_hearing_own_clock() -> bool:
    """The driver is the /clock source: with ``/use_sim_time`` rospy also subscribes it to its own
    /clock, so that every message it publishes comes back over TCP and wakes a receiving thread
    (which takes the interpreter lock from the simulation). Drop that subscription; the driver
    sets rospy's time itself when it publishes (True). False: no sim time, nothing to do."""
    sub = getattr(simtime, "_clock_sub", None)
    if sub is None:
        return False
    sub.unregister()
    simtime._clock_sub = None
    return True
