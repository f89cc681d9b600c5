"""Bar charts of benchmark results (matplotlib, no display)."""

from __future__ import annotations

from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)


def bars(
    path: Path,
    title: str,
    groups: Dict[str, Tuple[Optional[float], ...]],
    series: Sequence[str],
    log: bool = False,
    ylabel: str = "seconds",
) -> None:
    """Grouped bars: one group per key, one bar per series; ``None`` values are left out."""
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    n = len(series)
    width = 0.8 / n
    keys = list(groups)
    for i, name in enumerate(series):
        xs = [k + (i - (n - 1) / 2) * width for k in range(len(keys))]
        ys = [groups[g][i] for g in keys]
        pts = [(x, y) for x, y in zip(xs, ys) if y is not None]
        if not pts:
            continue
        rects = ax.bar([p[0] for p in pts], [p[1] for p in pts], width, label=name)
        ax.bar_label(rects, fmt="%.3g", fontsize=8)
    ax.set_xticks(range(len(keys)), keys)
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
