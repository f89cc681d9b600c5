"""The ``kit`` parameter: the shapes in play, as the user tells the robot which puzzle it faces.

One parameter in the launch namespace (a relative name, like ``robot_description``): a YAML list of
shape names or a comma-separated string. In simulation the launch sets it from the scenario; on a
real cell the user does (``kit:=``). Unset or empty means every shape of the puzzle.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import List, Optional

import rospy

from dual_arm_htn.config import ConfigError

#: The parameter's (relative) name.
KIT_PARAM = "kit"


def parse_kit(value, shapes: Sequence[str]) -> Optional[List[str]]:
    """The kit's shape names, in the puzzle's order, from the parameter's value.

    :param value: a list of names, a comma-separated string, or None / "" / [] (every shape).
    :param shapes: the puzzle's shape names.
    :returns: None for every shape, else the listed shapes.
    :raises ConfigError: not a list or string, or a name the puzzle does not have.
    """
    if value is None:
        return None
    if isinstance(value, str):
        names = [n.strip() for n in value.split(",")]
    elif isinstance(value, (list, tuple)):
        names = [str(n).strip() for n in value]
    else:
        raise ConfigError(
            f"{KIT_PARAM}: a list of shape names or a comma-separated string, got {value!r}"
        )
    names = [n for n in names if n]
    if not names:
        return None
    unknown = sorted(set(names) - set(shapes))
    if unknown:
        raise ConfigError(
            f"{KIT_PARAM}: unknown shape(s) {', '.join(unknown)}; the puzzle has {', '.join(shapes)}"
        )
    return [s for s in shapes if s in names]


def read_kit(shapes: Sequence[str], name: str = KIT_PARAM) -> Optional[List[str]]:
    """:func:`parse_kit` of the parameter ``name`` (None when unset).

    :raises ConfigError: a bad value.
    """
    return parse_kit(rospy.get_param(name, None), shapes)
