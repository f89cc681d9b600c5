"""The WAM driver's parameters (:mod:`dual_arm_htn.ros.wam_driver_node`), read once and checked:
``config/sim.yaml`` loaded into the node's private namespace, the robot from
``robot_description``.
"""

from __future__ import annotations

import math
from typing import Dict

import rospy

from dual_arm_htn.sim.params import SimError, load_sim_params


class DriverParams:
    """The node's parameters, read once and checked (``config/sim.yaml`` loaded into ``~``, the
    robot from ``robot_description``)."""

    def __init__(self):
        defaults = load_sim_params()
        self.sim: Dict[str, dict] = {}
        for section, values in defaults.items():
            given = rospy.get_param(f"~{section}", {})
            if not isinstance(given, dict):
                raise SimError(f"parameter ~{section} must be a mapping")
            unknown = sorted(set(given) - set(values))
            if unknown:
                raise SimError(f"unknown parameters ~{section}/{unknown}; known: {sorted(values)}")
            self.sim[section] = dict(values, **given)
        d = self.sim["driver"]
        self.scenario = str(rospy.get_param("~scenario", d["scenario"]))
        self.seed = int(rospy.get_param("~seed", d["seed"]))
        self.urdf = rospy.get_param("robot_description", None)
        if not isinstance(self.urdf, str) or "<robot" not in self.urdf:
            raise SimError(
                f"parameter {rospy.resolve_name('robot_description')} must hold the set-up's URDF"
                " (launch/inc/description.launch.xml loads it)"
            )
        self.clock_period = float(d["clock_period"])
        self.state_period = float(d["state_period"])
        self.idle_rate = float(d["idle_rate"])
        self.service_timeout = float(d["service_timeout"])
        self.send_timeout = float(d["send_timeout"])
        self.frame_delay = float(d["frame_delay"])
        self.realtime_factor = float(d["realtime_factor"])
        self.sync_window = float(d["sync_window"])
        self.on_reset = d["on_reset"] or []
        if not isinstance(self.on_reset, list) or not all(
            isinstance(n, str) for n in self.on_reset
        ):
            raise SimError(f"~driver/on_reset must be a list of service names, got {self.on_reset}")
        self.service_call_timeout = float(d["service_call_timeout"])
        if not (math.isfinite(self.realtime_factor) and self.realtime_factor >= 0):
            raise SimError(f"~driver/realtime_factor must be >= 0, got {self.realtime_factor}")
        for name in (
            "clock_period",
            "state_period",
            "idle_rate",
            "service_timeout",
            "send_timeout",
            "frame_delay",
            "service_call_timeout",
            "sync_window",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise SimError(f"~driver/{name} must be > 0, got {v}")
