"""The perception's parameters (config/perception.yaml), checked once: a bad or missing one fails
fast with its name."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Optional, Tuple

from dual_arm_htn.config import CONFIG_DIR, ConfigError, Puzzle, load_puzzle, parse_yaml


@dataclass(frozen=True)
class PerceptionParams:
    """Checked parameters of config/perception.yaml (see the comments there for meanings/units)."""

    hsv_ranges: Dict[str, Tuple[Tuple[Tuple[int, int, int], Tuple[int, int, int]], ...]]
    open_kernel_px: int
    min_area_ratio: float
    max_area_ratio: float
    merged_area_ratio: float
    merged_min_score: float
    table_face_min_dz: float
    table_face_max_dz: float
    side_depth_tol: float
    coarse_step_deg: float
    fine_step_deg: float
    yaw_coarse_step_deg: float
    yaw_fine_step_deg: float
    yaw_std_scale: float
    yaw_misfit_scale: float
    template_blur_px: float
    denoise_blur_px: float
    default_coverage_threshold: float
    similarity_floor: float
    similarity_temperature: float
    similarity_reference_px: float
    similarity_reference_score: float
    similarity_size_exponent: float
    sinkhorn_tol: float
    sinkhorn_max_iter: int
    track_gate: float
    close_look_radius: float
    image_timeout: float
    tf_timeout: float
    use_tf: bool

    @classmethod
    def from_dict(cls, d: dict, puzzle: Optional[Puzzle] = None) -> "PerceptionParams":
        """Check and convert a parameter dict (the YAML file or the node's private params).

        :raises ConfigError: naming the missing or invalid parameter.
        """
        puzzle = puzzle or load_puzzle()
        values = {}
        for f in cls.__dataclass_fields__.values():
            if f.name not in d:
                raise ConfigError(f"perception parameter {f.name!r} is missing")
            values[f.name] = d[f.name]
        ranges = {}
        raw = values["hsv_ranges"]
        if not isinstance(raw, dict):
            raise ConfigError("perception parameter 'hsv_ranges' must map colour -> list of boxes")
        for colour in puzzle.colours:
            if colour not in raw:
                raise ConfigError(f"perception parameter 'hsv_ranges' lacks colour {colour!r}")
            boxes = []
            for box in raw[colour]:
                try:
                    lo, hi = (tuple(int(v) for v in b) for b in box)
                except (TypeError, ValueError):
                    raise ConfigError(
                        f"hsv_ranges.{colour}: box {box!r} is not [[h,s,v],[h,s,v]]"
                    ) from None
                if len(lo) != 3 or len(hi) != 3 or any(a > b for a, b in zip(lo, hi)):
                    raise ConfigError(f"hsv_ranges.{colour}: box {box!r} needs 3 values, lo <= hi")
                if not (0 <= lo[0] and hi[0] <= 180 and 0 <= min(lo[1:]) and max(hi[1:]) <= 255):
                    raise ConfigError(
                        f"hsv_ranges.{colour}: box {box!r} outside H 0-180, S/V 0-255"
                    )
                boxes.append((lo, hi))
            if not boxes:
                raise ConfigError(f"hsv_ranges.{colour}: needs at least one box")
            ranges[colour] = tuple(boxes)
        values["hsv_ranges"] = ranges
        try:
            for k in ("open_kernel_px", "sinkhorn_max_iter"):
                values[k] = int(values[k])
            values["use_tf"] = bool(values["use_tf"])
            for k in cls.__dataclass_fields__:
                if k not in ("hsv_ranges", "open_kernel_px", "sinkhorn_max_iter", "use_tf"):
                    values[k] = float(values[k])
        except (TypeError, ValueError) as e:
            raise ConfigError(f"perception parameter has a wrong type: {e}") from None
        positive = (
            "min_area_ratio",
            "max_area_ratio",
            "merged_area_ratio",
            "side_depth_tol",
            "coarse_step_deg",
            "fine_step_deg",
            "yaw_coarse_step_deg",
            "yaw_fine_step_deg",
            "yaw_std_scale",
            "yaw_misfit_scale",
            "sinkhorn_tol",
            "track_gate",
            "close_look_radius",
            "image_timeout",
            "tf_timeout",
            "sinkhorn_max_iter",
        )
        for k in positive:
            if not values[k] > 0:
                raise ConfigError(f"perception parameter {k!r} must be > 0, got {values[k]}")
        if values["denoise_blur_px"] < 0:
            raise ConfigError("perception parameter 'denoise_blur_px' must be >= 0")
        if values["template_blur_px"] < 0:
            raise ConfigError("perception parameter 'template_blur_px' must be >= 0")
        if not 0 < values["default_coverage_threshold"] < 1:
            raise ConfigError("perception parameter 'default_coverage_threshold' must be in (0, 1)")
        if not values["similarity_reference_px"] > 0:
            raise ConfigError("perception parameter 'similarity_reference_px' must be > 0")
        if not 0 < values["similarity_reference_score"] <= 1:
            raise ConfigError("perception parameter 'similarity_reference_score' must be in (0, 1]")
        if not 0 <= values["similarity_size_exponent"] <= 3:
            raise ConfigError("perception parameter 'similarity_size_exponent' must be in [0, 3]")
        if values["similarity_temperature"] < 0:
            raise ConfigError("perception parameter 'similarity_temperature' must be >= 0")
        if not 0 <= values["merged_min_score"] < 1:
            raise ConfigError("perception parameter 'merged_min_score' must be in [0, 1)")
        if not 0 < values["similarity_floor"] < 1:
            raise ConfigError("perception parameter 'similarity_floor' must be in (0, 1)")
        if values["open_kernel_px"] < 0:
            raise ConfigError("perception parameter 'open_kernel_px' must be >= 0")
        if values["table_face_min_dz"] >= values["table_face_max_dz"]:
            raise ConfigError("need table_face_min_dz < table_face_max_dz")
        if values["min_area_ratio"] >= values["max_area_ratio"]:
            raise ConfigError("need min_area_ratio < max_area_ratio")
        return cls(**values)


def load_params(path: Optional[Path] = None, puzzle: Optional[Puzzle] = None) -> PerceptionParams:
    """Load and check config/perception.yaml (or another file)."""
    path = Path(path) if path else CONFIG_DIR / "perception.yaml"
    with open(path) as f:
        return PerceptionParams.from_dict(parse_yaml(f), puzzle)
