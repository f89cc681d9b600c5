"""The executive's perception client without a master: the depth image and camera_info that tell
whether a spot is in the ceiling camera's view, and what the arms cover, come on topics of their
own and can arrive after the observation's answer. Both are waited for (within ``DEPTH_WAIT_S``);
without them no spot is in view and no cover is predicted, so every piece taken as in stays to be
looked for and both arms go home to see."""

import threading
from types import SimpleNamespace

import pytest

from dual_arm_htn.ros import executive_clients as clients

STAMP = 10.6


def depth(stamp=STAMP):
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(to_sec=lambda: stamp)))


def client(monkeypatch, info=None):
    p = object.__new__(clients.RosPerception)
    p._cond, p._depth, p._info, p._stamp = threading.Condition(), depth(), info, STAMP
    p._occlusion = None
    # A camera only with camera_info (as the real one: its intrinsics come from it).
    monkeypatch.setattr(p, "_camera", lambda msg: None if p._info is None else "camera")
    monkeypatch.setattr(clients, "image_to_depth", lambda msg: "depth")
    monkeypatch.setattr(clients, "spot_in_view", lambda d, camera, spot: camera == "camera")
    return p


def later(fn, seconds=0.2):
    t = threading.Timer(seconds, fn)
    t.start()
    return t


def test_a_spot_waits_for_camera_info_that_comes_after_the_depth_image(monkeypatch):
    p = client(monkeypatch)
    t = later(lambda: p._on_info(SimpleNamespace(K=[1.0] * 9)))
    assert p.in_view((0.5, 0.0, 0.75))
    t.join()


def test_the_arm_cover_waits_for_camera_info_too(monkeypatch):
    p = client(monkeypatch)

    class Occlusion:
        def __init__(self, urdf, camera):
            assert camera == "camera"

        def hidden(self, joints, spots, radius):
            return {"picker": [0], "catcher": []}

    monkeypatch.setattr(clients, "Occlusion", Occlusion)
    monkeypatch.setattr(clients.rospy, "get_param", lambda name, default=None: "<robot/>")
    t = later(lambda: p._on_info(SimpleNamespace(K=[1.0] * 9)))
    assert p.hidden_by({"picker": (0.0,) * 7, "catcher": (0.0,) * 7}, [(0.5, 0.0, 0.75)]) == {
        "picker": [0],
        "catcher": [],
    }
    t.join()


def test_without_camera_info_a_spot_is_not_in_view(monkeypatch):
    monkeypatch.setattr(clients, "DEPTH_WAIT_S", 0.1)
    monkeypatch.setattr(clients.rospy, "logwarn_throttle", lambda *a, **k: None)
    assert not client(monkeypatch).in_view((0.5, 0.0, 0.75))


@pytest.mark.parametrize("stamp, seen", [(STAMP, True), (STAMP - 1.0, False)])
def test_only_the_depth_image_of_the_view_or_later_tells(monkeypatch, stamp, seen):
    monkeypatch.setattr(clients, "DEPTH_WAIT_S", 0.1)
    monkeypatch.setattr(clients.rospy, "logwarn_throttle", lambda *a, **k: None)
    p = client(monkeypatch, info=SimpleNamespace(K=[1.0] * 9))
    p._depth = depth(stamp)
    assert p.in_view((0.5, 0.0, 0.75)) is seen
