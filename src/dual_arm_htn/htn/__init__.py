"""The HTN planner of the paper (§V, Fig. 3) with geometric checks while planning, and strategies A-F.

How the executive calls it (no ROS needed here; the node and the executive share this library)::

    from dual_arm_htn.htn import HtnConfig, Planner, State, realise

    # geometry: any htn.geometry.Geometry -- the node layer passes its ROS client of the motion
    # planner, the unit tests htn.local_geometry.LocalGeometry (this library imports neither)
    planner = Planner(HtnConfig.load(), geometry)                 # once; thread-safe, keeps a memo
    # 1. build the state from perception/observe (blobs, S) and the joint states
    state = State.from_observation(obs.blobs, obs.S, {"picker": qp, "catcher": qc})
    # 2. plan the NEXT piece (E decides by pairs); plan.success / plan.error / plan.tree
    plan = planner.plan_next(state, "F", rng=random.Random(seed))   # rng: A and B pick at random
    # 3. realise and run the steps in order
    for step in plan.steps:
        if step.symbolic:                       # A, B, C: motions computed now (count as plan_s)
            step = realise(step, {"picker": qp, "catcher": qc}, planner.geometry)
        for seg in step.segments:               # "trajectory" | "gripper" | "dwell" | "examine"
            ...run it...
            # 4. after an "examine" segment: perception/examine(seg.blob) gives the new S (close
            #    view); check it with the planner's thresholds:
            if seg.kind == "examine" and not planner.examination_passes(new_belief, seg.blob, seg.shape):
                # re-plan from holding the piece: the plan continues with m2 (grasped: empty)
                state = State.from_observation(blobs, new_S, joints, holding=seg.blob,
                                               at={"picker": ("close-look",)})
                plan = planner.plan_next(state, strategy); break

After each inserted piece, observe again and call ``plan_next`` again. ``planner.plan_sequence``
chains ``plan_next`` over the predicted states (all remaining pieces; the ``htn/plan`` service uses it).

Modules: :mod:`.engine` (the HTN engine and its trace), :mod:`.state` (the state), :mod:`.plan`
(Plan / Step / Segment plain data), :mod:`.domain` (operators and methods m1..m22),
:mod:`.poses` (pose ids -> tool poses), :mod:`.geometry` (the geometry interface), :mod:`.memo`
(its memo), :mod:`.local_geometry` (an in-process geometry for tests), :mod:`.realise` (motions of
a step), :mod:`.registry` (the strategies A-F), :mod:`.strategies` (the planner).
"""

from dual_arm_htn.htn.plan import Plan, Segment, Step, Trajectory, TrajectoryPoint

# Bound after the submodule import, so that ``dual_arm_htn.htn.realise`` names the function.
from dual_arm_htn.htn.realise import realise
from dual_arm_htn.htn.state import HOME, Obj, State, pose_text
from dual_arm_htn.htn.strategies import HtnConfig, Planner

__all__ = [
    "Plan",
    "Segment",
    "Step",
    "Trajectory",
    "TrajectoryPoint",
    "State",
    "Obj",
    "HOME",
    "pose_text",
    "HtnConfig",
    "Planner",
    "realise",
]
