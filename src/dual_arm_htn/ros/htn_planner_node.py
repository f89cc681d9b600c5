"""The ``htn_planner`` node: service ``htn/plan`` (dual_arm_htn/HtnPlan).

Builds the state from ``perception/observe`` (blobs, S) and ``joint_states`` (both arms' joints, as
a driver or joint_state_publisher publishes them), keeps to the shapes of the
``kit`` parameter (read on every request: the shapes in play), plans with the requested strategy
every given piece in turn (:meth:`dual_arm_htn.htn.Planner.plan_sequence`) and answers the steps,
the total expected cost, the planning time and the decomposition tree. Nothing is executed, so a
user can plan from the shell::

    rosservice call /htn/plan "{strategy: 'F', pieces: [], observe: true}"

Parameters (private, config/htn.yaml): the planner's thresholds and costs (see that file), plus
``timeout`` (wall s per service call), ``startup_timeout`` (wall s to wait for perception's and
the motion planner's services before offering ``htn/plan``) and ``reconnect`` (wall s a call waits
for a perception or motion planner node that died to be respawned before it is made again);
``kit`` in the launch namespace (:mod:`dual_arm_htn.ros.kit`).
"""

from __future__ import annotations

import threading
from typing import Dict, List, Optional

import numpy as np
import rospy
from sensor_msgs.msg import JointState

from dual_arm_htn.config import ARMS, ConfigError, load_puzzle
from dual_arm_htn.htn import HtnConfig, Planner, State, registry
from dual_arm_htn.htn.plan import Plan, Trajectory, TrajectoryPoint
from dual_arm_htn.msg import PlanStep
from dual_arm_htn.perception.book import BeliefBook, Observation
from dual_arm_htn.ros.calls import CallError, Service
from dual_arm_htn.ros.geometry_client import RosGeometry, trajectory_to_msg
from dual_arm_htn.ros.kit import read_kit
from dual_arm_htn.srv import HtnPlan, HtnPlanResponse, Observe
from dual_arm_htn.wam import joint_names

NODE_KEYS = ("timeout", "startup_timeout", "reconnect")


def read_params() -> Dict[str, float]:
    """The node's private params: HtnConfig keys (sections flattened) + the node's own keys.

    :raises ConfigError: unknown or invalid parameter.
    """
    raw = rospy.get_param("~", {})
    flat = {}
    for k, v in raw.items():
        if isinstance(v, dict):
            flat.update(v)
        else:
            flat[k] = v
    node = {"timeout": 10.0, "startup_timeout": 60.0, "reconnect": 30.0}
    for k in NODE_KEYS:
        if k in flat:
            node[k] = float(flat.pop(k))
    if not (node["timeout"] > 0 and node["startup_timeout"] > 0):
        raise ConfigError("htn_planner: timeout and startup_timeout must be > 0")
    if not node["reconnect"] >= 0:  # 0: a dead server fails the call at once
        raise ConfigError("htn_planner: reconnect must be >= 0")
    return {"cfg": HtnConfig.from_dict(flat), **node}


def arm_joints(names, positions) -> Dict[str, List[float]]:
    """arm -> its 7 positions (joint 1 first), for every arm whose joints a JointState names."""
    pos = dict(zip(names, positions))
    return {
        arm: [float(pos[n]) for n in joint_names(arm)]
        for arm in ARMS
        if all(n in pos for n in joint_names(arm))
    }


def observation(response) -> Observation:
    """The :class:`~dual_arm_htn.perception.book.Observation` of a perception/observe response."""
    n, m = len(response.S.rows), len(response.S.cols)
    return Observation(
        list(response.blobs),
        list(response.S.rows),
        list(response.S.cols),
        np.array(response.S.data, dtype=float).reshape(n, m),
    )


def joined(plan_step) -> Optional[Trajectory]:
    """The step's trajectory segments joined in time (one arm set); None when it moves no arm."""
    trajs = [s.trajectory for s in plan_step.segments if s.kind == "trajectory"]
    if not trajs:
        return None
    names = trajs[0].joint_names
    pts: List[TrajectoryPoint] = []
    t0 = 0.0
    for tr in trajs:
        if tr.joint_names != names:
            break  # mixed arm sets: the first set only (the segments keep everything)
        for i, p in enumerate(tr.points):
            if pts and i == 0:
                continue
            pts.append(TrajectoryPoint(p.positions, p.velocities, t0 + p.time_from_start))
        t0 = pts[-1].time_from_start
    return Trajectory(names, tuple(pts))


class HtnPlannerNode:
    """The node's state: the planner, the last observation and the joint states."""

    def __init__(self, params: Dict):
        self.timeout = params["timeout"]
        # A respawned perception node is waited for and asked again (it keeps nothing this node
        # gave it: each observation is a request of its own).
        self.observe = Service(
            "perception/observe",
            Observe,
            self.timeout,
            persistent=True,
            reconnect=params["reconnect"],
        )
        # htn/plan is offered only once perception and the motion planner answer.
        self.observe.wait(params["startup_timeout"])
        geometry = RosGeometry(
            timeout=self.timeout,
            wait=params["startup_timeout"],
            reconnect=params["reconnect"],
        )
        self.planner = Planner(params["cfg"], geometry)
        self.shapes = load_puzzle().shape_names
        self._joints: Dict[str, Optional[List[float]]] = {a: None for a in ARMS}
        self._all_joints = threading.Event()  # set once every arm's joint states came in
        self._last_obs = None
        self._last_kit: Optional[List[str]] = None  # the kit when the last observation was made
        self._lock = threading.Lock()
        rospy.Subscriber("joint_states", JointState, self._on_joints, queue_size=1)

    def _on_joints(self, msg) -> None:
        self._joints.update(arm_joints(msg.name, msg.position))
        if all(q is not None for q in self._joints.values()):
            self._all_joints.set()

    def handle(self, req):
        """``htn/plan``: answers success=false with the reason on bad input or no plan."""
        resp = HtnPlanResponse()
        try:
            strategy = registry.get(req.strategy).letter
        except registry.UnknownStrategy as e:
            resp.success, resp.error = False, str(e)
            return resp
        # A request right after start-up may come before the first joint states (the driver
        # publishes them at its idle rate): wait for them up to the call timeout before refusing.
        self._all_joints.wait(self.timeout)
        missing = [a for a in ARMS if self._joints[a] is None]
        if missing:
            resp.success, resp.error = False, f"no joint_states yet of the {' and '.join(missing)}"
            return resp
        try:
            # The kit bounds S's columns, as in the executive (BeliefBook).
            kit = read_kit(self.shapes)
            book = BeliefBook(in_play=kit)
        except ConfigError as e:
            resp.success, resp.error = False, str(e)
            return resp
        with self._lock:
            # Another kit is another puzzle (a sim/reset): the last observation is of the old one.
            if req.observe or self._last_obs is None or kit != self._last_kit:
                try:
                    obs = self.observe()
                except CallError as e:
                    resp.success, resp.error = False, str(e)
                    return resp
                if not obs.success:
                    resp.success, resp.error = False, f"perception/observe: {obs.error}"
                    return resp
                self._last_obs, self._last_kit = obs, kit
            blobs, S = book.similarity(observation(self._last_obs))
            try:
                state = State.from_observation(blobs, S, dict(self._joints))
            except ValueError as e:
                resp.success, resp.error = False, f"observation: {e}"
                return resp
            known = set(state.pieces())
            unknown = sorted({p for p in req.pieces if p not in known})
            if unknown:
                resp.success = False
                resp.error = (
                    f"unknown piece(s) {', '.join(p[:20] for p in unknown[:10])}"
                    f"{' ...' if len(unknown) > 10 else ''}: the observed blobs are "
                    f"{', '.join(state.pieces()) or 'none'}"
                )
                return resp
            if len(set(req.pieces)) < len(req.pieces):
                resp.success = False
                resp.error = "a piece is named more than once in pieces"
                return resp
            plan: Plan = self.planner.plan_sequence(
                state, strategy, list(req.pieces) or None, in_order=req.in_order
            )
        return self.response(plan, resp)

    @staticmethod
    def response(plan: Plan, resp):
        """Fill an HtnPlanResponse from a :class:`Plan`."""
        resp.success, resp.error = plan.success, plan.error
        resp.total_cost, resp.planning_time = plan.total_cost, plan.planning_time
        resp.tree, resp.order = plan.tree, list(plan.order)
        for s in plan.steps:
            msg = PlanStep(op=s.op, args=list(s.args), arms=s.arms, expected_cost=s.cost)
            traj = joined(s)
            if traj is not None:
                msg.trajectory = trajectory_to_msg(traj)
            resp.steps.append(msg)
        return resp


def main() -> None:
    """Start the node; exit code 2 on a bad parameter, 3 when the services never appeared."""
    rospy.init_node("htn_planner")
    try:
        params = read_params()
    except ConfigError as e:
        rospy.logfatal(str(e))
        raise SystemExit(2) from None
    try:
        node = HtnPlannerNode(params)
    except CallError as e:
        rospy.logfatal(f"htn_planner: {e}")
        raise SystemExit(3) from None
    rospy.Service("htn/plan", HtnPlan, node.handle)
    rospy.loginfo("htn_planner: ready")
    rospy.spin()
