"""``make bench-sim``: speed of the simulated world with the ROS stack running.

Brings up ``launch/world.launch`` (master, wam_driver) and, as a ROS client, measures

- ``realtime_factor``: simulated seconds per wall second while the driver executes a dual-arm
  trajectory sent as one FollowJointTrajectory goal per arm with a shared stamp (median of 3, from
  the goals sent to both results received, so the node's /clock, joint-state and feedback
  publishing are included; the ``start_delay`` the goals wait for their stamp, at the wall rate, is
  left out of both times); ``realtime_factor_cpu`` is the same per CPU second of the driver
  process (independent of what else runs on the machine);
- ``render_ms``: wall milliseconds from a one-step trajectory goal sent to the camera info of the
  new RGB-D frame received (the driver renders and publishes a frame whenever the robot comes to
  rest), median of 10; ``service_ms`` is the round trip of ``sim/world_state`` (no render) for
  comparison, ``render_only_ms`` the in-process TinyRenderer call alone;
- ``inprocess_tick_us``: CPU microseconds per 240 Hz tick of the same motion in this process without
  ROS (the least of 3): what the physics and the world's loop cost.

Prints one JSON line last (targets: realtime_factor >= 30, render_ms <= 80) and writes it to
``<out>/sim.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np
import rospy
from sensor_msgs.msg import CameraInfo

from dual_arm_htn.ros.calls import wait_until
from dual_arm_htn.ros.sim_client import SimClient, process_cpu_seconds, world_launch
from dual_arm_htn.sim import reference as ref
from dual_arm_htn.sim.world import World


def main(argv=None) -> int:
    """Run the benchmark; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench", help="folder for sim.json and the roslaunch log")
    ap.add_argument(
        "--scenario", default="s2_ten_pieces", help="scenario (all ten pieces: the heaviest)"
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    local = World(args.scenario)
    local.render_camera()  # the first frame also loads the render-only copy of the scene
    t0 = time.perf_counter()
    for _ in range(5):
        local.render_camera()
    render_only_ms = (time.perf_counter() - t0) / 5 * 1000
    names = local.arm_joints["picker"] + local.arm_joints["catcher"]
    home = np.concatenate(
        [local.world_cfg["arms"]["picker"]["home"], local.world_cfg["arms"]["catcher"]["home"]]
    )
    # Both arms unfold over the table and back: about 2 x 4.4 s at the joint limits.
    away = home + np.array(
        [0.6, 1.2, 0.3, -1.6, 0.4, 0.5, 0.6, -0.6, 1.2, -0.3, -1.6, -0.4, 0.5, -0.6]
    )
    # The same motion in this process, without ROS: CPU microseconds per 240 Hz physics tick.
    tick_us = []
    for _ in range(3):
        pts = _trajectory(home, [away, home] * 2)
        cpu = time.thread_time()
        ok, err, dur = local.execute(names, pts)
        if not ok:
            raise SystemExit(f"bench-sim: in-process trajectory failed: {err}")
        tick_us.append((time.thread_time() - cpu) / (dur / local.dt) * 1e6)
    local.close()

    with world_launch(out / "bench_sim_roslaunch.log", args.scenario, 0) as launch_pid:
        rospy.init_node("bench_sim", anonymous=True, disable_signals=True)
        client = SimClient(timeout=60.0)
        rtf, rtf_cpu, traj_s = [], [], []
        for _k in range(3):
            start = np.concatenate([client.q("picker"), client.q("catcher")])
            # One long trajectory (home -> away -> home, four times: about 21 s) so that the
            # goal/result round trip and the Kinect frame rendered before the result weigh little.
            pts = _trajectory(start, [away, home] * 4)
            cpu = process_cpu_seconds(launch_pid, "wam_driver")
            t = time.perf_counter()
            res = client.execute(names, pts)
            wall = time.perf_counter() - t - client.start_delay
            cpu = process_cpu_seconds(launch_pid, "wam_driver") - cpu
            if not res.success:
                raise SystemExit(f"bench-sim: trajectory failed: {res.error}")
            moving = res.duration - client.start_delay
            rtf.append(moving / wall)
            rtf_cpu.append(moving / max(cpu, 1e-3))
            traj_s.append(moving)
        render, service = [], []
        frames = []
        sub = rospy.Subscriber(
            "kinect/rgb/camera_info", CameraInfo, lambda m: frames.append(m.header.stamp)
        )
        wait_until(lambda: frames, 10.0)
        for _ in range(10):
            seen = len(frames)
            q = np.concatenate([client.q("picker"), client.q("catcher")])
            t = time.perf_counter()
            client.send(names, [(0.0, q, None)], stamp=0.0)  # hold for one step
            if not wait_until(lambda n=seen: len(frames) > n, 10.0):
                raise SystemExit("bench-sim: no new Kinect frame after a one-step goal")
            render.append((time.perf_counter() - t) * 1000)
            t = time.perf_counter()
            client.world_state()
            service.append((time.perf_counter() - t) * 1000)
        sub.unregister()
        rospy.signal_shutdown("done")
    result = {
        "realtime_factor": round(statistics.median(rtf), 2),
        "render_ms": round(statistics.median(render), 1),
        # Simulated seconds per CPU second of the driver process: what the realtime factor would
        # be with a core to itself (the wall figure above counts the time other work takes the CPU).
        "realtime_factor_cpu": round(statistics.median(rtf_cpu), 2),
        "service_ms": round(statistics.median(service), 1),
        "render_only_ms": round(render_only_ms, 1),
        "inprocess_tick_us": round(min(tick_us), 1),
        "trajectory_s": round(statistics.median(traj_s), 2),
        "scenario": args.scenario,
        "load_avg_1min": round(
            os.getloadavg()[0], 2
        ),  # other work on the machine slows both figures
    }
    line = json.dumps(result)
    (out / "sim.json").write_text(line + "\n")
    print(line)
    return 0


def _trajectory(start, legs):
    """Joint moves through ``legs`` from ``start``, as one list of (t, q, qd) points."""
    pts = []
    for a, b in zip([start] + legs[:-1], legs):
        leg = ref.joint_move(a, b)
        t0 = pts[-1][0] if pts else 0.0
        pts += [(t0 + t, q, v) for t, q, v in (leg[1:] if pts else leg)]
    return pts


if __name__ == "__main__":
    raise SystemExit(main())
