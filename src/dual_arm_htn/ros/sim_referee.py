"""The simulator's referee of a run, a part of the ``wam_driver`` node (:mod:`dual_arm_htn.ros.
wam_driver_node`): the ROS side of :class:`dual_arm_htn.sim.referee.RunReferee`, which works on the
driver's own world. It belongs to the simulation, like the driver; nothing that plans or decides
talks to it, and it asks no service of anyone (no ground truth travels: the world is here).

With a run to referee (``~referee/out`` set; ``launch/inc/wam_driver.launch.xml``'s ``out``), it
draws ``scene_before.png`` when the driver starts; it checks the safety invariants on every joint
state the driver publishes and every arm motion the driver ends (in the driver's thread, with the
driver's own collision test: no copy of the world); once the executive's last ``htn/progress``
(phase ``finished`` or ``stopped``) has come and its ``metrics.json`` is on disk, it draws
``scene_after.png`` and rewrites the record atomically with the simulator's ``mistakes`` and the
``safety`` verdict, and prints it (the final metrics line). The driver's node then goes on (tests
and users may still ask it things).

How the launch still ends by itself, and a dead executive still leaves its record: in simulation
the executive is ``required`` as on a real cell, so its exit (or its death) makes roslaunch stop the
other nodes, the driver with SIGINT first. The driver's main loop then ends, and before the process
does, :meth:`RefereeRos.close` writes the record if it was not written yet: with "executive died"
when no last progress came and no record of this run is on disk (a SIGKILL). When the executive is
not ``required`` (rostests, ``demo_rviz.launch``), a thread asks its node whether it lives (its
XML-RPC server: a node killed stays registered) every ``~referee/liveness_period`` and finishes the
record when it does not. The record is always written in the driver's main thread (the one that
steps the world): the progress callback and the liveness thread only queue that work.

When the driver itself dies, nothing of the simulator's side remains: the executive's record names
the driver, with ``mistakes`` null (unknown: no robot can tell).

Params (``~referee/``, config/referee.yaml): ``out`` (empty: no run, no referee), ``strategy`` (the
run's), ``executive`` (its node name), ``startup_timeout``, ``liveness_period``, ``metrics_wait``,
``safety`` (the measurement margins).
"""

from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path
from typing import Callable, Optional

import rospy

from dual_arm_htn.msg import Progress
from dual_arm_htn.ros.calls import wait_until
from dual_arm_htn.ros.liveness import node_alive
from dual_arm_htn.sim import referee, safety
from dual_arm_htn.sim.params import SimError


class RefereeParams:
    """The referee's parameters (``~referee/``), read once and checked; ``out`` None: no run."""

    def __init__(self):
        p = rospy.get_param("~referee", {})
        if not isinstance(p, dict):
            raise SimError("parameter ~referee must be a mapping")
        out = str(p.get("out", "") or "")
        self.out: Optional[Path] = Path(out) if out else None
        self.strategy = str(p.get("strategy", ""))
        self.executive = rospy.resolve_name(str(p.get("executive", "executive")))
        for name, default in (
            ("startup_timeout", 60.0),
            ("liveness_period", 0.5),
            ("metrics_wait", 5.0),
        ):
            v = float(p.get(name, default))
            if not (math.isfinite(v) and v > 0):
                raise SimError(f"~referee/{name} must be > 0, got {v}")
            setattr(self, name, v)
        try:
            self.margins = safety.Margins.from_params(dict(p.get("safety", {})))
        except (TypeError, ValueError) as e:
            raise SimError(f"~referee/safety: {e}") from None


class RefereeRos:
    """The referee in the driver's node: see the module's docstring.

    :param params: its parameters (``out`` set).
    :param world: the driver's world.
    :param scenario: the run's scenario; :param seed: its seed.
    :param queue: hands a function to the driver's main thread.
    """

    def __init__(self, params: RefereeParams, world, scenario: str, seed: int, queue: Callable):
        self.params = params
        self.queue = queue
        params.out.mkdir(parents=True, exist_ok=True)
        run = {"scenario": scenario, "strategy": params.strategy, "seed": int(seed)}
        self.core = referee.RunReferee(world, params.out, run, params.margins)
        self._final: Optional[Progress] = None
        self._lock = threading.Lock()
        self._started = time.time()
        self._t0 = time.monotonic()
        self._seen_executive = False
        self._sub = rospy.Subscriber("htn/progress", Progress, self._on_progress, queue_size=20)
        threading.Thread(target=self._watch, daemon=True).start()

    @property
    def done(self) -> bool:
        """The record is written."""
        return self.core.record is not None

    # --- the driver's thread ----------------------------------------------------------------------
    def start(self) -> None:
        """``scene_before.png``: the world as the run finds it."""
        rospy.loginfo("referee: %s", self.core.draw("scene_before.png"))

    def sample(self, stamp: float, names, q, qd) -> None:
        """A published joint state (see :meth:`RunReferee.sample`)."""
        self.core.sample(stamp, names, q, qd)

    def motion_ended(self, outcome) -> None:
        """An arm's motion ended (see :meth:`RunReferee.motion_ended`)."""
        self.core.motion_ended(outcome)

    def finish(self, died: bool) -> None:
        """Write the record once (the first call does; later ones do nothing)."""
        if self.done:
            return
        path = self.params.out / "metrics.json"
        if not died:
            # The executive writes its record before its last message: normally already there.
            wait_until(lambda: referee.read_metrics(path) is not None, self.params.metrics_wait)
        metrics = referee.read_metrics(path)
        if died and metrics is not None and path.stat().st_mtime >= self._started:
            # It wrote its record of this run and ended before its last message came: the run did
            # end, the record stands.
            died = False
        record = self.core.finish(metrics, died)
        if not record["safety"]["ok"]:
            rospy.logerr("referee: safety: %s", "; ".join(record["safety"]["violations"]))
        print(json.dumps(record), flush=True)

    def close(self) -> None:
        """The node ends (roslaunch stops it when the required executive has ended): the record,
        if the last progress did not already bring it."""
        with self._lock:
            died = self._final is None
        try:
            self.finish(died)
        except OSError as e:
            rospy.logerr("referee: could not write the record: %s", e)

    # --- ROS threads ------------------------------------------------------------------------------
    def _on_progress(self, msg: Progress) -> None:
        if msg.phase not in referee.FINAL_PHASES:
            return
        with self._lock:
            if self._final is not None:
                return
            self._final = msg
        self.queue(lambda: self.finish(False))

    def _executive_alive(self) -> bool:
        """Its node answers; one not registered within ``startup_timeout`` counts as dead."""
        alive = node_alive(self.params.executive)
        if alive is None:
            if self._seen_executive:
                return False
            return time.monotonic() - self._t0 < self.params.startup_timeout
        self._seen_executive = True
        return alive

    def _watch(self) -> None:
        """Until the record is written or the node ends: the executive's death finishes it."""
        while not rospy.is_shutdown() and not self.done:
            with self._lock:
                if self._final is not None:
                    return
            if not self._executive_alive():
                # Its last message may still be on its way: a moment's grace.
                time.sleep(self.params.liveness_period)
                with self._lock:
                    died = self._final is None
                if died:
                    self.queue(lambda: self.finish(True))
                return
            time.sleep(self.params.liveness_period)
