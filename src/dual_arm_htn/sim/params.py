"""The simulation's parameters (``config/sim.yaml``) and its one error type."""

from __future__ import annotations

from typing import Optional

from dual_arm_htn.config import CONFIG_DIR, parse_yaml

SIM_YAML = "sim.yaml"


class SimError(ValueError):
    """A request to the simulation is invalid (unknown joint, wrong length, NaN, out of limits...)."""


def load_sim_params(overrides: Optional[dict] = None) -> dict:
    """``config/sim.yaml`` with ``overrides`` merged in (section dicts merge key by key).

    :raises SimError: an override names an unknown section or key.
    """
    with open(CONFIG_DIR / SIM_YAML) as f:
        params = parse_yaml(f)
    for section, value in (overrides or {}).items():
        if section not in params:
            raise SimError(f"unknown sim parameter section {section!r}; known: {sorted(params)}")
        if not isinstance(value, dict):
            raise SimError(f"sim parameter {section!r} must be a mapping of its keys")
        for key, v in value.items():
            if key not in params[section]:
                raise SimError(
                    f"unknown sim parameter {section}.{key}; known: {sorted(params[section])}"
                )
            params[section][key] = v
    return params
