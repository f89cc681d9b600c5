"""What the executive tells its observers while it runs (no ROS).

An observer (e.g. an RViz marker publisher, a recorder in a test) subclasses :class:`RunObserver`
and overrides the methods it needs; the executive calls them in the run's thread, in this order
for each round: :meth:`~RunObserver.observed`, :meth:`~RunObserver.planned`, then per step
:meth:`~RunObserver.step_started` ... :meth:`~RunObserver.step_finished`, with
:meth:`~RunObserver.piece` events in between, and :meth:`~RunObserver.finished` once at the end.
An observer must be quick (it holds up the robot) and must not raise: an exception ends the run
like any other bug.
"""

from __future__ import annotations

from typing import Sequence, Tuple

import numpy as np

#: The events of :meth:`RunObserver.piece`.
PIECE_EVENTS = ("picked", "examined", "pushed", "inserted", "misfit", "released")


class RunObserver:
    """No-op base class of the executive's observers."""

    def observed(
        self, observation, belief: Tuple[Sequence[str], Sequence[str], np.ndarray]
    ) -> None:
        """After every observation, with the belief the next plan is made from.

        :param observation: the :class:`~dual_arm_htn.perception.book.Observation` (ceiling view).
        :param belief: (rows, cols, S): blob ids, shapes and the similarity matrix rows x cols as
            planned with (inserted shapes gone, examined rows in).
        """

    def planned(self, plan) -> None:
        """A new plan (:class:`~dual_arm_htn.htn.plan.Plan`: its steps carry their trajectories)."""

    def step_started(self, plan, index: int) -> None:
        """Step ``plan.steps[index]`` starts."""

    def step_finished(self, plan, index: int, ok: bool) -> None:
        """Step ``plan.steps[index]`` ended; ``ok`` False when the plan stops there."""

    def piece(self, blob: str, event: str) -> None:
        """Something happened to a piece: ``event`` is one of :data:`PIECE_EVENTS`."""

    def finished(self, metrics: dict) -> None:
        """The run is over; ``metrics`` as written to metrics.json."""
