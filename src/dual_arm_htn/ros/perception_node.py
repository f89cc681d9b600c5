"""The ``perception`` node: a thin rospy adapter around :class:`dual_arm_htn.perception.perceiver.Perceiver`.

Subscribes ``kinect/rgb/image_raw`` (rgb8, bgr8, rgba8, bgra8), ``kinect/depth/image_raw`` (32FC1 m,
or 16UC1 mm) and ``kinect/rgb/camera_info``, the names a Kinect driver publishes under its namespace
(launch/inc/perception.launch.xml's ``camera`` arg remaps all three to another one); takes the
camera pose from TF (``world`` -> the colour image's frame_id, ``kinect_rgb_optical_frame`` when it
names none) or, if TF has none, from config/world.yaml. Provides ``perception/observe``
(Observe.srv), ``perception/examine`` (Examine.srv, its ``yaw`` the perception's own reading of the
close view), ``perception/restore_tracks`` (RestoreTracks.srv: a client gives a restarted node the
blob ids of the run), ``perception/reset`` (std_srvs/Trigger: forget the tracked blobs, for another
puzzle on the table; the simulator's ``sim/reset`` calls it) and publishes ``perception/debug_image``
(rgb8, latched).

Every request waits (wall-clock timeout ``~image_timeout``) for an RGB and a depth image stamped at or
after the sim time of the request, so that an observation never describes the world before the last
action; every failure answers ``success: false`` with the reason and the node stays up.
"""

from __future__ import annotations

import threading
import time
from typing import Optional, Tuple

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import Point
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger, TriggerResponse

from dual_arm_htn.config import ConfigError, load_puzzle, load_world
from dual_arm_htn.msg import Blob, LabeledMatrix
from dual_arm_htn.perception.belief import Belief, ScalingError
from dual_arm_htn.perception.camera import Camera, camera_from_world_yaml
from dual_arm_htn.perception.debug import draw_debug
from dual_arm_htn.perception.perceiver import Perceiver, PerceptionError, PerceptionParams
from dual_arm_htn.srv import (
    Examine,
    ExamineResponse,
    Observe,
    ObserveResponse,
    RestoreTracks,
    RestoreTracksResponse,
)
from dual_arm_htn.transforms import quat_to_matrix

WORLD_FRAME = "world"
#: The camera's optical frame when its images name none (header.frame_id empty).
DEFAULT_OPTICAL_FRAME = "kinect_rgb_optical_frame"


class ImageError(RuntimeError):
    """No usable image (timeout, unsupported encoding)."""


def image_to_rgb(msg: Image) -> np.ndarray:
    """sensor_msgs/Image (rgb8, bgr8, rgba8, bgra8) -> HxWx3 uint8 RGB, without cv_bridge."""
    ch = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4}.get(msg.encoding)
    if ch is None:
        raise ImageError(f"unsupported colour encoding {msg.encoding!r} (rgb8, bgr8, rgba8, bgra8)")
    buf = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.step)
    img = buf[:, : msg.width * ch].reshape(msg.height, msg.width, ch)[:, :, :3]
    if msg.encoding.startswith("bgr"):
        img = img[:, :, ::-1]
    return np.ascontiguousarray(img)


def image_to_depth(msg: Image) -> np.ndarray:
    """sensor_msgs/Image (32FC1 m or 16UC1 mm) -> HxW float32 metres (0 / NaN = no reading)."""
    if msg.encoding == "32FC1":
        dt, scale = np.dtype(np.float32), 1.0
    elif msg.encoding == "16UC1":
        dt, scale = np.dtype(np.uint16), 1e-3
    else:
        raise ImageError(f"unsupported depth encoding {msg.encoding!r} (32FC1, 16UC1)")
    dt = dt.newbyteorder(">" if msg.is_bigendian else "<")
    raw = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.step)
    row = raw[:, : msg.width * dt.itemsize]
    depth = np.ascontiguousarray(row).view(dt).reshape(msg.height, msg.width)
    return depth.astype(np.float32) * np.float32(scale)


def rgb_to_image(rgb: np.ndarray, stamp: rospy.Time, frame: str) -> Image:
    """HxWx3 uint8 RGB -> sensor_msgs/Image rgb8."""
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.height, msg.width = rgb.shape[:2]
    msg.encoding = "rgb8"
    msg.step = msg.width * 3
    msg.data = np.ascontiguousarray(rgb, np.uint8).tobytes()
    return msg


def labeled(belief: Belief, which: str) -> LabeledMatrix:
    """S or P of a belief as a LabeledMatrix (row-major)."""
    m = LabeledMatrix()
    m.rows = [str(r) for r in belief.rows]
    m.cols = [str(c) for c in belief.cols]
    m.data = [float(v) for v in np.asarray(getattr(belief, which)).ravel()]
    return m


class PerceptionNode:
    """The node's state: latest images, camera, and the perceiver (one request at a time)."""

    def __init__(self):
        raw = rospy.get_param("~")
        puzzle = load_puzzle()
        self.params = PerceptionParams.from_dict(raw, puzzle)  # fails fast naming the bad param
        self.world = load_world()
        self.perceiver = Perceiver(self.params, puzzle, self.world)
        self._fallback = camera_from_world_yaml(self.world)
        self._cond = threading.Condition()
        self._rgb: Optional[Image] = None
        self._depth: Optional[Image] = None
        self._info: Optional[CameraInfo] = None
        self._busy = threading.Lock()  # the perceiver (tracker, last observation) is not re-entrant
        self._warned_tf = False
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self.debug_pub = rospy.Publisher("perception/debug_image", Image, queue_size=1, latch=True)
        rospy.Subscriber("kinect/rgb/image_raw", Image, self._on_rgb, queue_size=1, buff_size=2**24)
        rospy.Subscriber(
            "kinect/depth/image_raw", Image, self._on_depth, queue_size=1, buff_size=2**24
        )
        rospy.Subscriber("kinect/rgb/camera_info", CameraInfo, self._on_info, queue_size=1)
        self.observe_srv = rospy.Service("perception/observe", Observe, self.observe)
        self.examine_srv = rospy.Service("perception/examine", Examine, self.examine)
        self.restore_srv = rospy.Service(
            "perception/restore_tracks", RestoreTracks, self.restore_tracks
        )
        self.reset_srv = rospy.Service("perception/reset", Trigger, self.reset)
        rospy.loginfo(
            "perception: ready (services perception/observe, perception/examine,"
            " perception/restore_tracks, perception/reset)"
        )

    # --------------------------------------------------------------- inputs
    def _on_rgb(self, msg: Image) -> None:
        with self._cond:
            self._rgb = msg
            self._cond.notify_all()

    def _on_depth(self, msg: Image) -> None:
        with self._cond:
            self._depth = msg
            self._cond.notify_all()

    def _on_info(self, msg: CameraInfo) -> None:
        with self._cond:
            self._info = msg

    def _wait_images(self, since: rospy.Time) -> Tuple[Image, Image, Optional[CameraInfo]]:
        """The newest RGB and depth images both stamped at or after ``since`` (wall timeout)."""
        deadline = time.monotonic() + self.params.image_timeout
        with self._cond:
            while True:
                rgb, depth = self._rgb, self._depth
                if (
                    rgb is not None
                    and depth is not None
                    and rgb.header.stamp >= since
                    and depth.header.stamp >= since
                ):
                    return rgb, depth, self._info
                left = deadline - time.monotonic()
                if left <= 0 or rospy.is_shutdown():
                    have = "none" if rgb is None else f"{rgb.header.stamp.to_sec():.3f}"
                    raise ImageError(
                        f"no Kinect image stamped at or after {since.to_sec():.3f} s within "
                        f"{self.params.image_timeout:.1f} s (latest rgb: {have}); is wam_driver up?"
                    )
                self._cond.wait(min(left, 0.1))

    def _lookup_camera_pose(self, frame: str):
        """The latest world -> optical frame transform, waiting up to ``~tf_timeout`` WALL seconds:
        tf2's own timeout sleeps in sim time, which stands still while the robot is idle."""
        deadline = time.monotonic() + self.params.tf_timeout
        while True:
            if self.tf_buffer.can_transform(WORLD_FRAME, frame, rospy.Time(0)):
                return self.tf_buffer.lookup_transform(WORLD_FRAME, frame, rospy.Time(0))
            if time.monotonic() >= deadline or rospy.is_shutdown():
                raise tf2_ros.LookupException(
                    f"no transform {WORLD_FRAME} -> {frame} within {self.params.tf_timeout:.1f} s"
                )
            time.sleep(0.02)

    def _camera(self, info: Optional[CameraInfo], frame: str, shape) -> Camera:
        """Intrinsics from camera_info (else world.yaml), pose from TF (else world.yaml)."""
        if info is not None and info.K[0] > 0:
            K = np.array(info.K, dtype=float).reshape(3, 3)
        else:
            K = self._fallback.K
        T = self._fallback.T_world_optical
        if self.params.use_tf:
            try:
                tr = self._lookup_camera_pose(frame)
                q, t = tr.transform.rotation, tr.transform.translation
                T = np.eye(4)
                T[:3, :3] = quat_to_matrix((q.x, q.y, q.z, q.w))
                T[:3, 3] = (t.x, t.y, t.z)
            except (
                tf2_ros.LookupException,
                tf2_ros.ConnectivityException,
                tf2_ros.ExtrapolationException,
            ) as e:
                if not self._warned_tf:
                    rospy.logwarn(
                        f"perception: no TF {WORLD_FRAME} -> {frame} ({e}); "
                        "using config/world.yaml's camera pose"
                    )
                    self._warned_tf = True
        return Camera(K, T, shape[1], shape[0])

    def _inputs(self):
        """The newest images, the camera that took them and their stamp and optical frame (the
        colour image's frame_id: a Kinect driver names its own)."""
        since = rospy.get_rostime()
        rgb_msg, depth_msg, info = self._wait_images(since)
        rgb, depth = image_to_rgb(rgb_msg), image_to_depth(depth_msg)
        if rgb.shape[:2] != depth.shape:
            raise ImageError(f"rgb {rgb.shape[:2]} and depth {depth.shape} sizes differ")
        frame = rgb_msg.header.frame_id.lstrip("/") or DEFAULT_OPTICAL_FRAME
        cam = self._camera(info, frame, rgb.shape)
        return rgb, depth, cam, rgb_msg.header.stamp, frame

    # --------------------------------------------------------------- services
    def _blob_msg(self, b) -> Blob:
        m = Blob()
        m.id = int(b.id)
        m.colour = b.colour
        m.position = Point(*[float(v) for v in b.position])
        m.yaw = float(b.yaw)
        m.area = float(b.area)
        m.isolation = float(b.isolation)
        m.shapes = list(b.shapes)
        m.similarity = [float(v) for v in b.similarity]
        m.yaws = [float(b.matches[s].yaw) if s in b.matches else float(b.yaw) for s in b.shapes]
        m.yaw_std = float(b.yaw_std)
        m.yaw_stds = [float(b.yaw_std_as(s)) for s in b.shapes]
        m.merged = bool(b.merged)
        return m

    def observe(self, req) -> ObserveResponse:
        """perception/observe: segment the newest table view."""
        res = ObserveResponse(success=False)
        try:
            with self._busy:
                rgb, depth, cam, stamp, frame = self._inputs()
                obs = self.perceiver.observe(rgb, depth, cam, stamp.to_sec())
            res.blobs = [self._blob_msg(b) for b in obs.blobs]
            res.S, res.P = labeled(obs.belief, "S"), labeled(obs.belief, "P")
            res.stamp = stamp.to_sec()
            res.success = True
            self.debug_pub.publish(
                rgb_to_image(
                    draw_debug(rgb, obs.blobs, obs.belief.S, obs.belief.P, obs.belief.cols),
                    stamp,
                    frame,
                )
            )
        except (ImageError, PerceptionError, ScalingError, ValueError) as e:
            res.error = f"observe: {e}"
            rospy.logwarn(f"perception: {res.error}")
        return res

    def reset(self, _req) -> TriggerResponse:
        """perception/reset: forget every tracked blob (another puzzle is on the table: blob ids
        restart, no old piece is kept as out of view)."""
        with self._busy:
            self.perceiver.reset()
        return TriggerResponse(success=True, message="perception: every tracked blob forgotten")

    def examine(self, req) -> ExamineResponse:
        """perception/examine: close look at the blob held at the close-look pose."""
        res = ExamineResponse(success=False)
        try:
            with self._busy:
                rgb, depth, cam, stamp, frame = self._inputs()
                out = self.perceiver.examine(rgb, depth, cam, int(req.blob_id))
            res.shapes = list(out.shapes)
            res.similarity = [float(v) for v in out.similarity]
            res.yaw = out.view_yaw
            res.S, res.P = labeled(out.belief, "S"), labeled(out.belief, "P")
            res.success = True
            i = out.belief.rows.index(str(out.blob.id))
            self.debug_pub.publish(
                rgb_to_image(
                    draw_debug(
                        rgb,
                        [out.blob],
                        out.belief.S[i : i + 1],
                        out.belief.P[i : i + 1],
                        out.belief.cols,
                    ),
                    stamp,
                    frame,
                )
            )
        except (ImageError, PerceptionError, ScalingError, ValueError, KeyError) as e:
            res.error = f"examine: {e}"
            rospy.logwarn(f"perception: {res.error}")
        return res

    def restore_tracks(self, req) -> RestoreTracksResponse:
        """perception/restore_tracks: the run's blob tracks from a client (after a restart)."""
        res = RestoreTracksResponse(success=False)
        try:
            with self._busy:
                self.perceiver.restore(
                    [
                        (b.id, b.colour, (b.position.x, b.position.y, b.position.z), b.isolation)
                        for b in req.blobs
                    ]
                )
            res.success = True
            rospy.loginfo(f"perception: {len(req.blobs)} blob tracks restored")
        except (PerceptionError, ValueError) as e:
            res.error = str(e)
            rospy.logwarn(f"perception: {res.error}")
        return res


def main() -> None:
    """Entry point of scripts/perception_node."""
    rospy.init_node("perception")
    try:
        PerceptionNode()
    except ConfigError as e:
        rospy.logfatal(f"perception: bad parameters: {e}")
        raise SystemExit(2) from None
    rospy.spin()
