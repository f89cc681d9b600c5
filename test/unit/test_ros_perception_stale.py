"""The executive's perception client without a master: the perception node answers with the newest
Kinect image stamped at or after its own ``/clock``, and that subscription may lag behind the robot
(seen in a fault rostest: the view after the first insertion showed the piece where it lay before
it was picked, so the insertion was taken as a misfit and the piece, already in, as vanished).
A view stamped before the robot's clock at the request is asked for again until a recent one
comes, within the perception timeout; a view that recent is taken at once."""

import threading
from types import SimpleNamespace

import pytest

from dual_arm_htn.ros import executive_clients as clients
from dual_arm_htn.ros.calls import CallError

#: The robot's clock when the view is asked for (the end of the insertion), and the stamp of the
#: frame rendered during the pick, before it.
NOW, OLD = 14.1375, 5.1125


class Node:
    """perception/observe: the frame of ``stamps`` in turn (the last one ever after)."""

    def __init__(self, *stamps):
        self.stamps, self.calls = list(stamps), 0

    def __call__(self):
        stamp = self.stamps[min(self.calls, len(self.stamps) - 1)]
        self.calls += 1
        blobs = [SimpleNamespace(id=0)] if stamp < NOW else []
        S = SimpleNamespace(
            rows=[str(b.id) for b in blobs], cols=["triangle"], data=[1.0] * len(blobs)
        )
        return SimpleNamespace(success=True, error="", blobs=blobs, S=S, stamp=stamp)


def client(node, timeout=1.0, now=lambda: NOW):
    p = object.__new__(clients.RosPerception)
    p._now, p._view_timeout, p.observe_srv = now, timeout, node
    p._restore_lock, p._tracks, p._stamp = threading.RLock(), {}, 0.0
    return p


def test_a_view_older_than_the_request_is_asked_for_again():
    node = Node(OLD, OLD, NOW)
    obs = client(node).observe()
    assert node.calls == 3
    assert obs.stamp == NOW and obs.rows == []  # the piece is not on the table: it went in


def test_a_view_as_recent_as_the_request_is_taken_at_once():
    node = Node(NOW - 0.001)  # within half a physics step of the request
    assert client(node).observe().stamp == NOW - 0.001
    assert node.calls == 1


def test_no_recent_view_within_the_timeout_is_an_error_not_an_old_view():
    with pytest.raises(CallError, match="no view of the table at or after 14.13"):
        client(Node(OLD), timeout=0.1).observe()


def test_without_a_clock_any_view_is_taken():
    node = Node(OLD)
    assert client(node, now=None).observe().stamp == OLD
