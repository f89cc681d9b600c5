"""``make demo-world``: bring the simulated world up, drive both arms through one synchronised motion
(a FollowJointTrajectory goal per arm with a shared stamp), and write two pictures: ``scene.png`` (an
oblique view of the whole set-up) and ``kinect.png`` (the ceiling camera's image as the driver
publishes it)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import rospy

from dual_arm_htn.ros.calls import CallError, wait_until
from dual_arm_htn.ros.sim_client import SimClient, world_launch
from dual_arm_htn.ros.sim_conversions import piece_states
from dual_arm_htn.sim import reference as ref
from dual_arm_htn.sim import snapshot
from dual_arm_htn.sim.world import World


def main(argv=None) -> int:
    """Run the demo; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out", default="out/demo", help="folder for scene.png, kinect.png and the logs"
    )
    ap.add_argument("--scenario", default="s1_five_pieces", help="scenario to show")
    ap.add_argument("--seed", type=int, default=0, help="camera noise seed")
    args = ap.parse_args(argv)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)

    # Goal configurations from PyBullet IK on a local copy of the world: the catcher shows the
    # octagram's cavity while the picker goes above a piece, both in one synchronised motion; the
    # motion is tried on the local copy first so that the one sent is collision-free.
    local = World(args.scenario, args.seed)
    names = local.arm_joints["picker"] + local.arm_joints["catcher"]
    home = np.concatenate(
        [local.world_cfg["arms"]["picker"]["home"], local.world_cfg["arms"]["catcher"]["home"]]
    )
    catcher_goal = ref.show_cavity_config(local, "octagram")
    goal = None
    for pid in sorted(
        local.pieces, key=lambda i: -local.piece_pose(i)[0][1]
    ):  # farthest from the sphere first
        grasp = ref.grasp_configs(local, pid) if catcher_goal is not None else None
        if grasp is None:
            continue
        cand = np.concatenate([grasp[0], catcher_goal])
        ok, _, _ = local.execute(names, ref.joint_move(home, cand))
        local.reset(args.scenario, args.seed)
        if ok:
            goal = cand
            break
    if goal is None:
        print("demo: no collision-free demo motion found", file=sys.stderr)
        return 1

    with world_launch(out / "roslaunch.log", args.scenario, args.seed):
        rospy.init_node("demo", anonymous=True, disable_signals=True)
        try:
            client = SimClient(timeout=60.0)
            start = np.concatenate([client.q("picker"), client.q("catcher")])
            t = time.perf_counter()
            res = client.execute(names, ref.joint_move(start, goal))
            wall = time.perf_counter() - t
            if not res.success:
                print(f"demo: the motion failed: {res.error}", file=sys.stderr)
                return 1
            print(
                f"demo: both arms moved in {res.duration:.2f} s of simulated time ({wall:.2f} s wall)"
            )
            st = client.world_state()
            # The Kinect frame published after the motion (stamped at or after its end).
            end = st.sim_time
            wait_until(lambda: client.images.get("rgb") is not None, 10.0)
            rgb = client.latest_rgb()
            snapshot.save_png(out / "kinect.png", rgb)
            # The oblique view: the driver's state copied into the local world.
            snapshot.mirror(
                local,
                {"picker": client.q("picker"), "catcher": client.q("catcher")},
                piece_states(st.pieces),
            )
            snapshot.save_png(out / "scene.png", snapshot.render_scene(local))
        except CallError as e:
            print(f"demo: {e}", file=sys.stderr)
            return 1
        finally:
            rospy.signal_shutdown("demo done")
    print(
        json.dumps(
            {
                "demo": "world",
                "scene": str(out / "scene.png"),
                "kinect": str(out / "kinect.png"),
                "motion_s": round(res.duration, 3),
                "sim_time": round(end, 3),
            }
        )
    )
    return 0
