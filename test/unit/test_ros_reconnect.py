"""Clients that survive a respawned server (no master: rospy's proxy, lookup and wait replaced by a
fake cell of servers that die and come back under a new address)."""

import time

import pytest
import rospy

from dual_arm_htn.ros import calls
from dual_arm_htn.ros.calls import CallError, Service
from dual_arm_htn.ros.geometry_client import RosGeometry


class Cell:
    """The servers of one service: the current one's address, whether it lives, what it answers."""

    def __init__(self):
        self.server, self.alive, self.calls, self.back_after = "rosrpc://h:1", True, [], 0

    def die(self, new_server: str, back_after: int = 0):
        self.alive, self.next, self.back_after = False, new_server, back_after

    def wait_for_service(self, name, timeout=None):
        if not self.alive:
            if self.back_after < 0:
                raise rospy.ROSException("timeout")
            if self.back_after > 0:
                self.back_after -= 1
                raise rospy.ROSException("not yet")
            self.server, self.alive = self.next, True


@pytest.fixture
def cell(monkeypatch):
    c = Cell()

    class Proxy:
        def __init__(self, name, srv_type, persistent=False):
            self.server = c.server

        def __call__(self, **kwargs):
            if not c.alive or self.server != c.server:
                raise rospy.ServiceException("transport error completing service call")
            if kwargs.get("refuse"):
                raise rospy.ServiceException("service responded with an error")
            c.calls.append((self.server, kwargs))
            return (self.server, kwargs)

        def close(self):
            pass

    monkeypatch.setattr(calls.rospy, "ServiceProxy", Proxy)
    monkeypatch.setattr(calls.rospy, "wait_for_service", c.wait_for_service)
    monkeypatch.setattr(Service, "lookup", lambda self: c.server if c.alive else "rosrpc://h:1")
    return c


def test_a_call_that_finds_its_server_dead_waits_for_the_new_one_and_is_made_again(cell):
    seen = []
    s = Service("motion/plan", object, persistent=True, reconnect=5.0, on_connect=seen.append)
    assert s(q=1) == ("rosrpc://h:1", {"q": 1})
    cell.die("rosrpc://h:2", back_after=3)
    assert s(q=2) == ("rosrpc://h:2", {"q": 2})
    # The owner heard of both servers, before the call went to the new one.
    assert seen == ["rosrpc://h:1", "rosrpc://h:2"]
    assert s.reconnections == 1


def test_a_server_that_does_not_come_back_fails_the_call_naming_the_service(cell):
    s = Service("motion/plan", object, persistent=True, reconnect=0.2)
    s(q=1)
    cell.die("rosrpc://h:2", back_after=-1)
    with pytest.raises(CallError, match="motion/plan.*not offered again"):
        s(q=2)
    # Gone for good: the next calls do not each wait the whole reconnect time again.
    s.reconnect = 30.0
    t0 = time.monotonic()
    with pytest.raises(CallError, match="not offered again within 1 s"):
        s(q=3)
    assert time.monotonic() - t0 < 2 * calls.DOWN_RECHECK_S + 0.5
    # Back: it works again, and waits the whole time after the next death.
    cell.alive, cell.server = True, "rosrpc://h:3"
    assert s(q=4)[0] == "rosrpc://h:3" and not s._down


def test_a_living_server_that_refuses_is_not_asked_for_ever(cell):
    seen = []
    s = Service("motion/plan", object, persistent=True, reconnect=5.0, on_connect=seen.append)
    with pytest.raises(CallError, match="responded with an error"):
        s(refuse=True)
    assert set(seen) == {"rosrpc://h:1"}  # the same server each time: nothing to re-send


def test_without_reconnect_a_dead_server_fails_at_once(cell):
    s = Service("perception/observe", object, persistent=False)
    s(q=1)
    cell.die("rosrpc://h:2")
    with pytest.raises(CallError, match="transport error"):
        s(q=2)
    assert cell.calls == [("rosrpc://h:1", {"q": 1})]


def test_the_geometry_client_gives_a_new_motion_planner_the_last_scene(monkeypatch):
    g = RosGeometry(wait=0)
    sent = []

    class Reply:
        success, error, scene_version = True, "", 3

    def scene(**request):
        sent.append((g._server, request))
        return Reply()

    monkeypatch.setattr(g, "_scene", scene)
    g._connected("rosrpc://h:1")
    assert g.update_scene([], held="4", held_shape="circle") == 3
    g._connected("rosrpc://h:1")  # another service of the same planner
    assert len(sent) == 1
    g._connected("rosrpc://h:2")  # the planner was respawned
    assert len(sent) == 2 and sent[1][1] == sent[0][1]
    assert sent[1][1]["held"] == "4" and g.scenes_resent == 1


def test_connect_on_a_rospy_without_the_proxys_internals_leaves_the_connection_to_the_first_call(
    cell,
):
    # connect() uses rospy 1.15-1.16's ServiceProxy internals (rospy has no public call for it); the
    # fake proxy has none of them: no warm-up and no error, and the first call still connects.
    s = Service("motion/plan", object, persistent=True, reconnect=0.0)
    assert s.connect() is False
    assert s(x=1) == ("rosrpc://h:1", {"x": 1})
