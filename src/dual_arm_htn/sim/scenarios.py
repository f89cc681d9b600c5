"""Scenarios: where the puzzle pieces lie on the table at the start of a run.

A scenario file (``config/scenarios/<name>.yaml``) lists pieces by id with their shape and pose on the
table (x, y of the footprint's centroid in the world frame, yaw about world z). This module loads and
checks them and generates new seeded layouts (``scripts/generate_scenario``). No PyBullet, no ROS.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
import yaml

from dual_arm_htn.config import CONFIG_DIR, Puzzle, load_puzzle, parse_yaml
from dual_arm_htn.sim.geometry import outline_distance, place_polygon

SCENARIO_DIR = CONFIG_DIR / "scenarios"

#: Where pieces may lie (world x, y ranges): the picker's half of the table, within its reach with the
#: tool pointing down, in the ceiling camera's view and away from the catcher's sphere.
REGION_X = (0.33, 0.67)
REGION_Y = (0.05, 0.42)

#: The open gripper's fingers in the grasp frame (tool x along the piece x): inner face, outer face
#: and half width (m); must agree with the finger boxes of urdf_model.py.
FINGER_INNER = 0.040
FINGER_OUTER = 0.052
FINGER_HALF_WIDTH = 0.010
#: Extra clearance a finger needs around a neighbour to descend safely (m).
FINGER_MARGIN = 0.003
#: Smallest outline gap of a tidy (non-cluttered) layout (m).
TIDY_GAP = 0.015
#: A generated layout's name: ``random``, ``random-10``, ``random-10-clutter``, ``random-clutter``.
RANDOM_SPEC = re.compile(r"random(?:-(\d+))?(-clutter)?")


class ScenarioError(ValueError):
    """A scenario name, file or layout is invalid."""


@dataclass(frozen=True)
class Placement:
    """One piece of a scenario.

    :param id: piece id ("0", "1", ...), unique in the scenario.
    :param shape: shape name of config/puzzle.yaml.
    :param x: world x of the footprint centroid (m).
    :param y: world y (m).
    :param yaw: rotation of the piece x axis about world z (rad).
    """

    id: str
    shape: str
    x: float
    y: float
    yaw: float


@dataclass
class Scenario:
    """A named layout of pieces."""

    name: str
    pieces: List[Placement]
    description: str = ""
    seed: Optional[int] = None
    extra: Dict[str, object] = field(default_factory=dict)

    def by_id(self) -> Dict[str, Placement]:
        """Pieces keyed by id."""
        return {p.id: p for p in self.pieces}


def outline(p: Placement, puzzle: Puzzle) -> np.ndarray:
    """The piece's footprint placed on the table (world x, y)."""
    return place_polygon(puzzle.shapes[p.shape].polygon, p.x, p.y, p.yaw)


def finger_rects(x: float, y: float, grasp_yaw: float) -> List[np.ndarray]:
    """Footprints of the two open fingers of a grasp at (x, y) with the tool x at ``grasp_yaw``."""
    m = FINGER_MARGIN
    rects = []
    for sign in (1.0, -1.0):
        x0, x1 = sign * (FINGER_INNER - m), sign * (FINGER_OUTER + m)
        lo, hi = min(x0, x1), max(x0, x1)
        w = FINGER_HALF_WIDTH + m
        r = np.array([[lo, -w], [hi, -w], [hi, w], [lo, w]])
        rects.append(place_polygon(r, x, y, grasp_yaw))
    return rects


def grasp_yaws(p: Placement, puzzle: Puzzle) -> List[float]:
    """The tool yaws that grasp a piece: its yaw plus multiples of its symmetry period, modulo pi
    (the two-finger gripper is symmetric under a half turn); 12 samples for a circle."""
    sym = puzzle.shapes[p.shape].symmetry
    period = math.pi / 6 if sym == 0 else 2 * math.pi / sym
    out = []
    k = 0
    while k * period < math.pi - 1e-9 or (not out):
        out.append(p.yaw + k * period)
        k += 1
        if k > 24:
            break
    return out


def grasp_blockers(sc: Scenario, piece_id: str, puzzle: Puzzle) -> List[str]:
    """Ids of the pieces that block every grasp of ``piece_id`` (empty = graspable).

    A grasp is blocked when a finger of the open gripper, lowered around the piece, would touch a
    neighbour's outline.
    """
    pieces = sc.by_id()
    p = pieces[piece_id]
    others = {q.id: outline(q, puzzle) for q in sc.pieces if q.id != piece_id}
    blockers: set = set()
    for yaw in grasp_yaws(p, puzzle):
        hit = [
            oid
            for oid, poly in others.items()
            if any(outline_distance(r, poly) <= 0.0 for r in finger_rects(p.x, p.y, yaw))
        ]
        if not hit:
            return []
        blockers.update(hit)
    return sorted(blockers)


def validate(sc: Scenario, puzzle: Optional[Puzzle] = None, min_gap: float = 0.002) -> List[str]:
    """Problems of a layout (empty when valid): unknown or repeated shapes and ids, pieces outside the
    region, overlapping outlines (gap below ``min_gap``)."""
    puzzle = puzzle or load_puzzle()
    problems = []
    ids = [p.id for p in sc.pieces]
    if len(set(ids)) != len(ids):
        problems.append("repeated piece ids")
    shapes = [p.shape for p in sc.pieces]
    if len(set(shapes)) != len(shapes):
        problems.append("a shape appears twice (the puzzle has one piece per shape)")
    if not sc.pieces:
        problems.append("no pieces")
    for p in sc.pieces:
        if p.shape not in puzzle.shapes:
            problems.append(f"piece {p.id}: unknown shape {p.shape!r}")
            continue
        if not all(math.isfinite(v) for v in (p.x, p.y, p.yaw)):
            problems.append(f"piece {p.id}: pose is not finite")
            continue
        if not (REGION_X[0] <= p.x <= REGION_X[1] and REGION_Y[0] <= p.y <= REGION_Y[1]):
            problems.append(
                f"piece {p.id}: ({p.x:.3f}, {p.y:.3f}) outside the region {REGION_X} x {REGION_Y}"
            )
    if problems:
        return problems
    polys = [outline(p, puzzle) for p in sc.pieces]
    for i in range(len(polys)):
        for j in range(i + 1, len(polys)):
            d = outline_distance(polys[i], polys[j])
            if d < min_gap:
                problems.append(
                    f"pieces {sc.pieces[i].id} and {sc.pieces[j].id}: gap {d * 1000:.1f} mm"
                )
    return problems


def from_dict(doc: dict, name: str = "") -> Scenario:
    """A scenario from its YAML document.

    :raises ScenarioError: on missing or malformed entries.
    """
    if not isinstance(doc, dict) or not isinstance(doc.get("pieces"), list):
        raise ScenarioError(f"scenario {name!r}: needs a list `pieces`")
    pieces = []
    for k, e in enumerate(doc["pieces"]):
        try:
            pieces.append(
                Placement(
                    str(e["id"]),
                    str(e["shape"]),
                    float(e["x"]),
                    float(e["y"]),
                    float(e.get("yaw", 0.0)),
                )
            )
        except (KeyError, TypeError, ValueError) as err:
            raise ScenarioError(
                f"scenario {name!r}: piece #{k} needs id, shape, x, y (yaw): {err}"
            ) from None
    return Scenario(
        str(doc.get("name", name)), pieces, str(doc.get("description", "")), doc.get("seed")
    )


def to_yaml(sc: Scenario) -> str:
    """The YAML text of a scenario (loadable by :func:`load`)."""
    head = ["# " + line for line in textwrap.wrap(sc.description or sc.name, 96)]
    head.append(
        "# Pieces: id, shape (config/puzzle.yaml), x, y of the footprint centroid (world, m), yaw (rad)."
    )
    body = {"name": sc.name, "description": " ".join(sc.description.split())}
    if sc.seed is not None:
        body["seed"] = int(sc.seed)
    text = yaml.safe_dump(body, sort_keys=False, width=10000)
    lines = ["pieces:"]
    for p in sc.pieces:
        lines.append(
            f'  - {{id: "{p.id}", shape: {p.shape}, x: {p.x:.4f}, y: {p.y:.4f}, yaw: {p.yaw:.4f}}}'
        )
    return "\n".join(head) + "\n" + text + "\n".join(lines) + "\n"


def _cut(text: str, n: int = 80) -> str:
    """``text`` for an error message, a huge one cut to its first ``n`` characters."""
    return text if len(text) <= n else text[:n] + "..."


def load(spec: str, seed: int = 0, puzzle: Optional[Puzzle] = None) -> Scenario:
    """Load a scenario by name (``config/scenarios/<name>.yaml``), by file path, or
    ``"random[-N][-clutter]"`` (the seeded generator: N pieces, 5 by default, tidy unless
    ``-clutter``; e.g. ``random-10-clutter``).

    :raises ScenarioError: unknown name, unreadable file or invalid layout.
    """
    puzzle = puzzle or load_puzzle()
    generated = RANDOM_SPEC.fullmatch(spec)
    if generated:
        n = int(generated.group(1) or 5)
        return generate(seed, n, bool(generated.group(2)), puzzle)
    path = Path(spec)
    if not path.suffix:
        path = SCENARIO_DIR / f"{spec}.yaml"
    try:
        is_file = path.is_file()
    except (OSError, ValueError):  # a name too long for the file system, a NUL in it
        is_file = False
    if not is_file:
        known = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
        raise ScenarioError(
            f"unknown scenario {_cut(spec)!r}: not a file; known names: {known} or"
            " 'random[-N][-clutter]'"
        )
    try:
        doc = parse_yaml(path.read_text())
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(f"scenario {_cut(spec)!r}: unreadable: {e}") from None
    except yaml.YAMLError as e:
        raise ScenarioError(f"scenario {_cut(spec)!r}: bad YAML: {e}") from None
    sc = from_dict(doc, path.stem)
    problems = validate(sc, puzzle)
    if problems:
        raise ScenarioError(f"scenario {spec!r}: " + "; ".join(problems))
    return sc


def generate(
    seed: int, pieces: int = 5, clutter: bool = False, puzzle: Optional[Puzzle] = None
) -> Scenario:
    """A seeded random layout of ``pieces`` pieces (distinct shapes).

    Tidy layouts put the pieces on a jittered 4 x 3 grid of the region so that every piece is
    graspable (outline gaps >= ``TIDY_GAP``). With ``clutter``, about a third of the pieces are then
    moved next to another one (outline gap 4-12 mm, in a random direction) so that some grasp needs a
    push first. The same seed always gives the same layout.

    :raises ScenarioError: ``pieces`` outside 1..10.
    """
    puzzle = puzzle or load_puzzle()
    names = puzzle.shape_names
    if not 1 <= pieces <= len(names):
        raise ScenarioError(f"pieces must be in 1..{len(names)}, got {pieces}")
    rng = np.random.default_rng(seed)
    gx = np.linspace(REGION_X[0] + 0.025, REGION_X[1] - 0.025, 4)
    gy = np.linspace(REGION_Y[0] + 0.03, REGION_Y[1] - 0.03, 3)
    slots = [(x, y) for x in gx for y in gy]
    for _attempt in range(200):
        shapes = list(rng.choice(names, size=pieces, replace=False))
        chosen = rng.choice(len(slots), size=pieces, replace=False)
        placed = []
        for k, (shape, s) in enumerate(zip(shapes, chosen)):
            x = float(np.clip(slots[s][0] + rng.uniform(-0.012, 0.012), *REGION_X))
            y = float(np.clip(slots[s][1] + rng.uniform(-0.012, 0.012), *REGION_Y))
            placed.append(
                Placement(
                    str(k),
                    str(shape),
                    round(x, 4),
                    round(y, 4),
                    round(float(rng.uniform(-math.pi, math.pi)), 4),
                )
            )
        sc = Scenario(f"random_{seed}{'_clutter' if clutter else ''}", placed, seed=seed)
        if validate(sc, puzzle, TIDY_GAP):
            continue
        if any(grasp_blockers(sc, p.id, puzzle) for p in sc.pieces):
            continue
        break
    else:
        raise ScenarioError(f"no valid tidy layout of {pieces} pieces found for seed {seed}")
    if clutter and pieces >= 2:
        sc = _clutter(sc, rng, puzzle)
    kind = (
        "cluttered: some pieces need a push before a grasp"
        if clutter
        else "tidy: every piece graspable"
    )
    sc.description = (
        f"Generated by scripts/generate_scenario --seed {seed} --pieces {pieces}"
        + (" --clutter" if clutter else "")
        + f" ({kind})."
    )
    return sc


def _clutter(sc: Scenario, rng: np.random.Generator, puzzle: Puzzle) -> Scenario:
    """Move about a third of the pieces next to another one (gap 4-12 mm)."""
    pieces = list(sc.pieces)
    n_move = max(1, int(math.ceil(len(pieces) / 3)))
    order = list(rng.permutation(len(pieces)))
    moved = 0
    for i in order:
        if moved >= n_move:
            break
        for _try in range(30):
            j = int(rng.integers(len(pieces)))
            if j == i:
                continue
            gap = float(rng.uniform(0.004, 0.012))
            ang = float(rng.uniform(-math.pi, math.pi))
            d = np.array([math.cos(ang), math.sin(ang)])
            b = pieces[j]
            # Bisection on the centre distance until the outline gap is the wanted one.
            lo, hi = 0.0, 0.15
            cand = None
            for _ in range(30):
                mid = (lo + hi) / 2
                c = Placement(
                    pieces[i].id, pieces[i].shape, b.x + mid * d[0], b.y + mid * d[1], pieces[i].yaw
                )
                g = outline_distance(outline(c, puzzle), outline(b, puzzle))
                if g < gap:
                    lo = mid
                else:
                    hi = mid
                    cand = c
            if cand is None:
                continue
            cand = Placement(cand.id, cand.shape, round(cand.x, 4), round(cand.y, 4), cand.yaw)
            trial = pieces[:i] + [cand] + pieces[i + 1 :]
            if not validate(Scenario(sc.name, trial), puzzle, 0.003):
                pieces = trial
                moved += 1
                break
    return Scenario(sc.name, pieces, sc.description, sc.seed)


def generate_main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line of ``scripts/generate_scenario``: ``--seed N [--pieces K] [--clutter] [--out F]``."""
    ap = argparse.ArgumentParser(
        description="Write a seeded random layout of puzzle pieces (scenario YAML)."
    )
    ap.add_argument("--seed", type=int, required=True, help="random seed (same seed, same layout)")
    ap.add_argument("--pieces", type=int, default=5, help="number of pieces, 1..10 (default 5)")
    ap.add_argument(
        "--clutter", action="store_true", help="put some pieces too close to grasp (push needed)"
    )
    ap.add_argument("--out", help="output file (default: stdout)")
    args = ap.parse_args(argv)
    try:
        text = to_yaml(generate(args.seed, args.pieces, args.clutter))
    except ScenarioError as e:
        print(f"generate_scenario: {e}", file=sys.stderr)
        return 2
    if args.out:
        Path(args.out).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


def kit(sc: Scenario) -> List[str]:
    """The shapes of a scenario's pieces, sorted (the ``kit`` parameter: which puzzle the robot
    faces, not where the pieces are nor which is which)."""
    return sorted({p.shape for p in sc.pieces})


def kit_text(sc: Scenario) -> str:
    """:func:`kit` as the ``kit`` parameter's value: the names comma-separated."""
    return ",".join(kit(sc))


def kit_main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line of ``scripts/scenario_kit``: ``SCENARIO SEED``; prints the kit without a newline
    (a launch file's ``<param command=...>`` takes the output as it is)."""
    ap = argparse.ArgumentParser(description="Print the shapes of a scenario, comma-separated.")
    ap.add_argument("scenario", help="a name in config/scenarios/, a file, or random")
    ap.add_argument("seed", type=int, nargs="?", default=0, help="seed of a random layout")
    args = ap.parse_args(argv)
    try:
        text = kit_text(load(args.scenario, args.seed))
    except ScenarioError as e:
        print(f"scenario_kit: {e}", file=sys.stderr)
        return 2
    sys.stdout.write(text)
    return 0
