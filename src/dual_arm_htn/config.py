"""Loading of the shared configuration: the puzzle (``config/puzzle.yaml``) and the set-up
(``config/world.yaml``).

Every part (simulation, perception, planning) reads the puzzle through this module so that there is
one source of truth. Nothing here talks to ROS: rospkg only reads the ``package.xml`` files on
``ROS_PACKAGE_PATH`` to find the package's share folder.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import rospkg
import yaml

PACKAGE = "dual_arm_htn"


class ConfigError(ValueError):
    """A configuration file is missing a key or holds an invalid value."""


@functools.lru_cache(maxsize=1)
def share_dir() -> Path:
    """The package's share folder: where its ``config/``, ``launch/`` and ``urdf/`` are.

    Found by rospkg on ``ROS_PACKAGE_PATH`` (set by a workspace's ``setup.bash``), as ``rospack
    find`` and ``$(find dual_arm_htn)`` find it: the package's source folder when a devel space is
    sourced, ``share/dual_arm_htn`` when an install space is. rospkg reads ``package.xml`` files
    only and needs no master. Every file of the package is looked up from here, never from this
    module's own path (which in an install space is the Python package's, not the share folder).

    :raises ConfigError: the package is on no ``ROS_PACKAGE_PATH`` (no workspace sourced).
    """
    try:
        return Path(rospkg.RosPack().get_path(PACKAGE))
    except rospkg.ResourceNotFound:
        raise ConfigError(
            f"package {PACKAGE} is not on ROS_PACKAGE_PATH "
            f"({os.environ.get('ROS_PACKAGE_PATH', 'unset')}): source the setup.bash of a "
            "workspace that has it (devel or install space)"
        ) from None


#: The package's ``config/`` folder (overridable with ``DUAL_ARM_HTN_CONFIG`` for tests).
CONFIG_DIR = Path(os.environ.get("DUAL_ARM_HTN_CONFIG") or share_dir() / "config")

ARMS = ("picker", "catcher")
N_JOINTS = 7


@dataclass(frozen=True)
class Shape:
    """One puzzle shape: a footprint polygon extruded by ``height``.

    :param name: shape name, e.g. ``"hexagon"``.
    :param colour: colour name of the single piece of this shape.
    :param polygon: (N, 2) counter-clockwise vertices in metres, centred on the centroid.
    :param symmetry: order of rotational symmetry; 0 means any rotation (a circle).
    :param height: extrusion height in metres.
    """

    name: str
    colour: str
    polygon: np.ndarray
    symmetry: int
    height: float

    @property
    def area(self) -> float:
        """Footprint area in m^2."""
        return polygon_area(self.polygon)

    @property
    def radius(self) -> float:
        """Radius of the smallest origin-centred circle enclosing the footprint (m)."""
        return float(np.max(np.linalg.norm(self.polygon, axis=1)))


@dataclass(frozen=True)
class Cavity:
    """A cavity of the sphere: its frame in the sphere (catcher tool) frame.

    :param shape: the shape that fits.
    :param position: centre of the cavity opening on the sphere surface (m, sphere frame).
    :param rotation: 3x3 rotation of the cavity frame in the sphere frame; column 2 is the outward
        normal, column 0 the footprint's x axis.
    """

    shape: str
    position: np.ndarray
    rotation: np.ndarray

    @property
    def normal(self) -> np.ndarray:
        """Outward unit normal in the sphere frame."""
        return self.rotation[:, 2]


@dataclass(frozen=True)
class Puzzle:
    """The whole puzzle: shapes, colours and the sphere."""

    shapes: Dict[str, Shape]
    colours: Dict[str, Tuple[Tuple[float, float, float], Tuple[str, ...]]]
    sphere_radius: float
    cavities: Dict[str, Cavity]
    cavity_clearance: float
    height: float

    def shapes_of(self, colour: str) -> Tuple[str, ...]:
        """The shape names of one colour, in the file's order."""
        try:
            return self.colours[colour][1]
        except KeyError:
            raise ConfigError(f"unknown colour {colour!r}; known: {sorted(self.colours)}") from None

    def rgb(self, colour: str) -> Tuple[float, float, float]:
        """RGB of a colour in [0, 1]."""
        return self.colours[colour][0]

    @property
    def shape_names(self) -> List[str]:
        """All shape names in the file's order."""
        return list(self.shapes)


def polygon_area(poly: np.ndarray) -> float:
    """Signed-area magnitude of a simple polygon (shoelace formula)."""
    x, y = poly[:, 0], poly[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)


def _centre(poly: np.ndarray) -> np.ndarray:
    """Shift a polygon so its area centroid is the origin."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = cross.sum() / 2.0
    cx = ((x + xn) * cross).sum() / (6 * a)
    cy = ((y + yn) * cross).sum() / (6 * a)
    return poly - np.array([cx, cy])


def _footprint(name: str, spec: dict) -> np.ndarray:
    if "polygon" in spec:
        poly = np.asarray(spec["polygon"], dtype=float)
    elif "regular" in spec:
        n, r, start = spec["regular"]
        ang = np.radians(start) + 2 * np.pi * np.arange(int(n)) / int(n)
        poly = r * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    elif "star" in spec:
        n, ro, ri = spec["star"]
        ang = np.pi * np.arange(2 * int(n)) / int(n)
        rad = np.where(np.arange(2 * int(n)) % 2 == 0, ro, ri)
        poly = np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
    elif "ellipse" in spec:
        a, b = spec["ellipse"]
        ang = 2 * np.pi * np.arange(48) / 48
        poly = np.stack([a * np.cos(ang), b * np.sin(ang)], axis=1)
    elif "sector" in spec:
        r, deg = spec["sector"]
        half = np.radians(deg) / 2
        ang = np.linspace(-half, half, 17)
        arc = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
        poly = np.vstack([[0.0, 0.0], arc])
    else:
        raise ConfigError(f"shape {name!r}: needs one of polygon, regular, star, ellipse, sector")
    if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3:
        raise ConfigError(f"shape {name!r}: footprint must have at least 3 (x, y) vertices")
    # Counter-clockwise order.
    x, y = poly[:, 0], poly[:, 1]
    if np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) < 0:
        poly = poly[::-1]
    return _centre(poly)


def rotation_from_normal(
    normal: Sequence[float], up: Sequence[float] = (0.0, 0.0, 1.0)
) -> np.ndarray:
    """A rotation whose z column is ``normal`` and whose x column is horizontal (orthogonal to ``up``)."""
    z = np.asarray(normal, dtype=float)
    z = z / np.linalg.norm(z)
    x = np.cross(up, z)
    if np.linalg.norm(x) < 1e-9:  # normal parallel to up: any horizontal x
        x = np.array([1.0, 0.0, 0.0])
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


#: libyaml's safe loader when PyYAML has it: the same documents in a tenth of the pure-Python
#: parser's time (every node reads a few of these files as it starts).
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def parse_yaml(stream):
    """``yaml.safe_load`` of a text or an open file, with libyaml's parser when there is one."""
    return yaml.load(stream, Loader=_SAFE_LOADER)


def load_puzzle(path: Optional[Path] = None) -> Puzzle:
    """Load ``config/puzzle.yaml``.

    :param path: another puzzle file (default: the package's).
    :raises ConfigError: on a missing key or an inconsistent file (a shape of two colours, ...).
    """
    path = Path(path) if path else CONFIG_DIR / "puzzle.yaml"
    with open(path) as f:
        doc = parse_yaml(f)
    try:
        height = float(doc["height"])
        colours = {
            c: (tuple(float(v) for v in spec["rgb"]), tuple(spec["shapes"]))
            for c, spec in doc["colours"].items()
        }
        shapes = {}
        for name, spec in doc["shapes"].items():
            colour = spec["colour"]
            if colour not in colours or name not in colours[colour][1]:
                raise ConfigError(f"shape {name!r}: colour {colour!r} does not list it")
            shapes[name] = Shape(
                name, colour, _footprint(name, spec), int(spec["symmetry"]), height
            )
        listed = [s for _, (_, ss) in colours.items() for s in ss]
        if sorted(listed) != sorted(shapes) or len(set(listed)) != len(listed):
            raise ConfigError("every shape must belong to exactly one colour")
        sph = doc["sphere"]
        radius = float(sph["radius"])
        cavities = {}
        for name, (az, el) in sph["cavities"].items():
            if name not in shapes:
                raise ConfigError(f"cavity for unknown shape {name!r}")
            az, el = math.radians(az), math.radians(el)
            n = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
            # The footprint's x axis is horizontal in the sphere frame's xy sense: orthogonal to the
            # sphere's z axis (pick a stable tangent); near the pole fall back to x.
            cavities[name] = Cavity(name, radius * n, rotation_from_normal(n))
        if sorted(cavities) != sorted(shapes):
            raise ConfigError("the sphere needs exactly one cavity per shape")
        return Puzzle(shapes, colours, radius, cavities, float(sph["cavity_clearance"]), height)
    except KeyError as e:
        raise ConfigError(f"{path}: missing key {e}") from None


def load_yaml(name: str) -> dict:
    """Load ``config/<name>`` as a dict."""
    with open(CONFIG_DIR / name) as f:
        return parse_yaml(f)


def load_world() -> dict:
    """Load ``config/world.yaml``."""
    return load_yaml("world.yaml")
