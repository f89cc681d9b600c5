"""Benchmark of the perception on the simulated Kinect (no ROS): over seeded 10-piece layouts (the
pieces of s2_ten_pieces, placed by the scenario generator), the table-view and close-look accuracy
(argmax of P's row = the true shape), the position error of the blobs, the table view's yaw error
and the processing times.

Prints one JSON line last::

    {"table_view_accuracy", "close_look_accuracy", "position_error_mm", "observe_ms", "examine_ms",
     "yaw_error_deg": {"median", "p90", "max", "within_tolerance", "within_2std", "n"},
     "yaw_error_by_shape": {shape: {...}}, ...}

``position_error_mm`` is the largest 3-D distance between a piece's true base centre and its blob's
(mean and 95th percentile are reported too); times are medians of wall-clock milliseconds for one
640x480 frame, images already in memory (rendering is the simulator's cost, not perception's).

The yaw error of a piece is that of its blob's yaw as its true shape (the yaw an insertion of that
shape uses), against the simulator's truth, modulo the shape's symmetry (degrees; shapes of any
rotation left out). ``within_tolerance`` is the share within the cavity's yaw tolerance
(config/sim.yaml ``insertion.yaw_tolerance_deg``); ``within_2std`` the share within twice the
reported ``yaw_std`` (about 0.95 if the std is calibrated; None when no std is reported).

``clutter`` is the same view on cluttered layouts (scenario ``random-10-clutter``, seeds 1000 up,
as ``make soak`` plays them): ``pairs`` counts the pieces of one colour whose outlines are less
than ``CLOSE_GAP`` apart (the colour image's blur joins them), ``split`` those the view gives a
blob each (each piece's nearest blob its own, within ``GRASP_TOLERANCE`` of its centre), the
centre error (mm) of those pieces' blobs, ``merged`` the blobs marked as pieces seen as one, and
the median ``observe_ms`` of those views.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from dual_arm_htn.perception.camera import Camera
from dual_arm_htn.perception.perceiver import Perceiver, PerceptionError, load_params
from dual_arm_htn.sim.reference import hold_at_close_look
from dual_arm_htn.sim.scenarios import generate, outline, outline_distance
from dual_arm_htn.sim.world import World
from dual_arm_htn.transforms import wrap_symmetric, yaw_of_quat

N_PIECES = 10  # all ten shapes, as in s2_ten_pieces
CLUTTER_SEED = 1000  # the first seed of make soak's cluttered layouts
CLOSE_GAP = 0.015  # m: pieces of one colour closer than this may blur into one colour blob
GRASP_TOLERANCE = 0.005  # m: a grasp at the blob's centre still takes the piece


def _nearest(blobs, position):
    return min(blobs, key=lambda b: np.linalg.norm(b.position[:2] - np.asarray(position[:2])))


def yaw_error(blob, piece: dict, symmetry: int):
    """(error, its reported std) in degrees of ``blob``'s yaw as ``piece``'s true shape, modulo
    the symmetry; None when the blob has no match for that shape (another colour)."""
    m = blob.matches.get(piece["shape"])
    if m is None:
        return None
    err = wrap_symmetric(m.yaw - yaw_of_quat(piece["quaternion"]), symmetry)
    return math.degrees(err), math.degrees(m.yaw_std)


def yaw_stats(errors, tolerance_deg: float) -> dict:
    """Median, 90th percentile, max of |error| (deg), the shares within the tolerance and within
    twice the reported std, over (error, std) pairs."""
    if not errors:
        return {"n": 0}
    e = np.array([x for x, _ in errors])
    sd = np.array([s for _, s in errors])
    known = np.isfinite(sd)
    return {
        "n": int(e.size),
        "median": round(float(np.median(e)), 2),
        "p90": round(float(np.percentile(e, 90)), 2),
        "max": round(float(e.max()), 2),
        "within_tolerance": round(float(np.mean(e <= tolerance_deg)), 4),
        "within_2std": (
            round(float(np.mean(e[known] <= 2.0 * sd[known])), 4) if known.any() else None
        ),
    }


def close_pairs(layout, puzzle, gap: float = CLOSE_GAP):
    """The pairs of placements of one colour whose outlines are less than ``gap`` apart."""
    out = []
    for k, a in enumerate(layout.pieces):
        for b in layout.pieces[k + 1 :]:
            if puzzle.shapes[a.shape].colour != puzzle.shapes[b.shape].colour:
                continue
            if outline_distance(outline(a, puzzle), outline(b, puzzle)) < gap:
                out.append((a, b))
    return out


def _table_view(world, perceiver, layout, seed: int):
    """The ceiling camera's view of ``layout`` as the perceiver sees it afresh, the wall
    milliseconds its observation took, and the camera."""
    world.reset(layout, seed)
    rgb, depth, K, T = world.render_camera()
    cam = Camera(K, T, rgb.shape[1], rgb.shape[0])
    perceiver.reset()
    t0 = time.perf_counter()
    obs = perceiver.observe(rgb, depth, cam, stamp=0.0)
    return obs, (time.perf_counter() - t0) * 1e3, cam


def clutter(layouts: int, world, perceiver) -> dict:
    """The table view on cluttered layouts: close same-colour pairs and how many are split
    right (see the module docstring)."""
    pairs = split = merged = missed = 0
    errors, t_obs = [], []
    for seed in range(CLUTTER_SEED, CLUTTER_SEED + layouts):
        layout = generate(seed, pieces=N_PIECES, clutter=True, puzzle=world.puzzle)
        obs, ms, _ = _table_view(world, perceiver, layout, seed)
        t_obs.append(ms)
        missed += max(0, len(layout.pieces) - len(obs.blobs))
        merged += sum(bool(b.merged) for b in obs.blobs)
        for pair in close_pairs(layout, world.puzzle):
            pairs += 1
            if not obs.blobs:
                continue
            near = [_nearest(obs.blobs, (p.x, p.y)) for p in pair]
            err = [float(np.linalg.norm(b.position[:2] - (p.x, p.y))) for b, p in zip(near, pair)]
            if near[0].id != near[1].id and max(err) < GRASP_TOLERANCE:
                split += 1
                errors.extend(1e3 * e for e in err)
    e = np.asarray(errors) if errors else np.asarray([math.nan])
    return {
        "layouts": layouts,
        "pairs": pairs,
        "split": split,
        "centre_error_mm": {
            "median": round(float(np.median(e)), 2),
            "p90": round(float(np.percentile(e, 90)), 2),
            "max": round(float(e.max()), 2),
        },
        "merged": merged,
        "missed_blobs": missed,
        "observe_ms": round(float(np.median(t_obs)), 1),
    }


def run(
    layouts: int = 20, first_seed: int = 0, close_looks: bool = True, clutter_layouts: int = 70
) -> dict:
    """Run the benchmark and return its figures (see the module docstring)."""
    world = World("s2_ten_pieces", first_seed)
    perceiver = Perceiver(load_params(), world.puzzle, world.world_cfg)
    table_ok = table_n = close_ok = close_n = missed = 0
    errors, t_obs, t_ex = [], [], []
    confusions: dict = {}
    yaw_errors: dict = {}  # shape -> [(error, std)] (deg)
    tolerance = float(world.params["insertion"]["yaw_tolerance_deg"])
    for seed in range(first_seed, first_seed + layouts):
        layout = generate(seed, pieces=N_PIECES, puzzle=world.puzzle)
        obs, ms, cam = _table_view(world, perceiver, layout, seed)
        t_obs.append(ms)
        truth = world.world_state()["pieces"]
        missed += max(0, len(truth) - len(obs.blobs))
        for piece in truth:
            table_n += 1
            if not obs.blobs:
                continue
            b = _nearest(obs.blobs, piece["position"])
            errors.append(1e3 * float(np.linalg.norm(b.position - np.asarray(piece["position"]))))
            symmetry = world.puzzle.shapes[piece["shape"]].symmetry
            ye = yaw_error(b, piece, symmetry) if symmetry else None
            if ye is not None:
                yaw_errors.setdefault(piece["shape"], []).append(ye)
            guess = obs.belief.best(str(b.id))
            table_ok += guess == piece["shape"]
            if guess != piece["shape"]:
                key = f"{piece['shape']}->{guess}"
                confusions[key] = confusions.get(key, 0) + 1
        if not close_looks:
            continue
        table_obs = obs
        for piece in truth:
            b = _nearest(table_obs.blobs, piece["position"])
            hold_at_close_look(world, piece["id"], use_arm=False)
            rgb2, depth2, _, _ = world.render_camera()
            perceiver.last = table_obs  # each close look starts from the table view's belief
            close_n += 1
            t0 = time.perf_counter()
            try:
                res = perceiver.examine(rgb2, depth2, cam, b.id)
            except PerceptionError:
                continue
            t_ex.append((time.perf_counter() - t0) * 1e3)
            close_ok += res.belief.best(str(b.id)) == piece["shape"]
            world.reset(layout, seed)
    err = np.asarray(errors) if errors else np.asarray([np.inf])
    return {
        "table_view_accuracy": table_ok / max(1, table_n),
        "close_look_accuracy": close_ok / max(1, close_n) if close_looks else None,
        "position_error_mm": float(err.max()),
        "position_error_mean_mm": float(err.mean()),
        "position_error_p95_mm": float(np.percentile(err, 95)),
        "yaw_error_deg": yaw_stats(sum(yaw_errors.values(), []), tolerance),
        "yaw_error_by_shape": {s: yaw_stats(v, tolerance) for s, v in sorted(yaw_errors.items())},
        "yaw_tolerance_deg": tolerance,
        "observe_ms": float(np.median(t_obs)),
        "examine_ms": float(np.median(t_ex)) if t_ex else None,
        "layouts": layouts,
        "pieces": table_n,
        "missed_blobs": missed,
        "confusions": confusions,
        "clutter": clutter(clutter_layouts, world, perceiver) if clutter_layouts else None,
        "camera_noise": world.params["camera_noise"],
    }


def main(argv=None) -> int:
    """Command line: ``python3 -m dual_arm_htn.benchmark.perception [--out DIR] [--layouts N]``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, help="folder for perception.json")
    ap.add_argument("--layouts", type=int, default=20, help="number of seeded layouts")
    ap.add_argument("--seed", type=int, default=0, help="first seed")
    ap.add_argument(
        "--clutter", type=int, default=70, help="cluttered layouts (seeds 1000 up; 0 = none)"
    )
    args = ap.parse_args(argv)
    result = run(args.layouts, args.seed, clutter_layouts=args.clutter)
    line = json.dumps(result, sort_keys=False)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "perception.json").write_text(line + "\n")
    print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
