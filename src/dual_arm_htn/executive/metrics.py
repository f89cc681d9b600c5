"""One run's metrics and result (no ROS).

The metrics object has the keys of the system's metrics line, in its order: ``plan_s`` the wall
seconds spent computing plans and motions, ``exec_s`` the simulated seconds that passed from the
run's start to its end (thinking costs no simulated time), ``total_s = plan_s + exec_s`` as in the
paper's Table I. ``mistakes`` (releases at another shape's cavity) is null: no robot knows that, the
simulator (the driver, as the run's referee) fills it in once the run is over. ``completed`` is true only when every piece
went in; ``error`` says why a run stopped ("" when it completed).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import List, Optional


@dataclass
class Metrics:
    """One run's metrics (the system's metrics line).

    :ivar replans: re-plans counted as the paper's §VI defines them (None for A and B).
    :ivar mistakes: None (the executive cannot tell a mistake from a piece that did not fit).
    """

    scenario: str
    strategy: str
    seed: int
    plan_s: float = 0.0
    exec_s: float = 0.0
    replans: Optional[int] = 0
    mistakes: Optional[int] = None
    inserted: int = 0
    pieces: int = 0
    #: blob ids of pieces gone from the table while nobody handled them (someone took them away):
    #: ``completed`` is then true when every other piece went in.
    vanished: List[str] = field(default_factory=list)
    completed: bool = False
    error: str = ""
    wall_s: float = 0.0

    @property
    def total_s(self) -> float:
        """plan_s + exec_s, as in Table I."""
        return self.plan_s + self.exec_s

    def as_dict(self) -> dict:
        """The metrics object with the keys of the metrics line, in its order."""
        return {
            "scenario": self.scenario,
            "strategy": self.strategy,
            "seed": self.seed,
            "plan_s": round(self.plan_s, 4),
            "exec_s": round(self.exec_s, 3),
            "total_s": round(self.total_s, 3),
            "replans": self.replans,
            "mistakes": self.mistakes,
            "inserted": self.inserted,
            "pieces": self.pieces,
            "vanished": list(self.vanished),
            "completed": self.completed,
            "error": self.error,
            "wall_s": round(self.wall_s, 2),
        }

    def line(self) -> str:
        """The metrics as one JSON line."""
        return json.dumps(self.as_dict())


@dataclass
class RunResult:
    """The end of a run: metrics, whether the puzzle was solved, and why it stopped."""

    metrics: Metrics
    solved: bool
    reason: str
    trees: List[str] = field(default_factory=list)
    plans: List[str] = field(default_factory=list)
    replan_times: List[float] = field(default_factory=list)
