"""The strategies A-F of the paper's §VI in one table: what each believes, how it chooses the next
piece, whether it plans at all, how it uses the domain and how far it looks ahead.

Everything that names a strategy reads it from here: the planner (:mod:`.strategies`), the
executive (re-plans are not counted for an automaton), the ``htn_planner`` and ``executive`` nodes
(which letters they accept), the launch files' documentation of their ``strategy`` argument
(checked by a unit test) and the tests.

    >>> get("e").horizon
    2
    >>> [s.letter for s in STRATEGIES.values() if s.automaton]
    ['A', 'B']
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict

from dual_arm_htn.htn.domain import Options

#: How a strategy chooses the next piece (paper §VI).
RANDOM = "random"
LEAST_ENTROPY = "least entropy"
LOWEST_COST = "lowest cost"
LOWEST_Y = "lowest y"


class UnknownStrategy(ValueError):
    """A strategy letter that is not one of the paper's."""


@dataclass(frozen=True)
class Strategy:
    """One strategy of §VI.

    :param letter: ``"A"`` .. ``"F"``.
    :param name: the paper's name for it.
    :param description: one line: what it does.
    :param order: how it chooses the next piece: :data:`RANDOM` (any piece, at random),
        :data:`LEAST_ENTROPY` or :data:`LOWEST_Y` (the first plannable piece in that order),
        :data:`LOWEST_COST` (every candidate planned, the cheapest taken).
    :param automaton: True when it has no symbolic planner (a fixed operator sequence); its
        re-plans are not counted (the paper's "-").
    :param options: how it uses the HTN domain.
    :param horizon: pieces planned ahead to choose the next one (E: every ordered pair).
    """

    letter: str
    name: str
    description: str
    order: str
    automaton: bool
    options: Options
    horizon: int = 1


_ONE_ARM = dict(geometric=False, dual_arm=False, home_between=True)
_GEOMETRIC = dict(geometric=True, dual_arm=True, home_between=False, examine="needed")

#: Letter -> :class:`Strategy`, in the paper's order.
STRATEGIES: Dict[str, Strategy] = {
    s.letter: s
    for s in (
        Strategy(
            "A",
            "always believe perception",
            "automaton, a random piece, one arm at a time, home between moves, no examinations",
            RANDOM,
            True,
            Options(**_ONE_ARM, examine="never"),
        ),
        Strategy(
            "B",
            "never believe perception",
            "as A, always examining the piece",
            RANDOM,
            True,
            Options(**_ONE_ARM, examine="always"),
        ),
        Strategy(
            "C",
            "examine when necessary",
            "symbolic HTN without geometry, one arm at a time, home frequently, the least-entropy "
            "piece first",
            LEAST_ENTROPY,
            False,
            Options(**_ONE_ARM, examine="needed"),
        ),
        Strategy(
            "D",
            "lowest cost plan",
            "HTN with geometric checks for every piece, the cheapest plan",
            LOWEST_COST,
            False,
            Options(**_GEOMETRIC),
        ),
        Strategy(
            "E",
            "lowest cost plan with a longer horizon",
            "as D over every ordered pair of pieces, the first piece of the cheapest pair",
            LOWEST_COST,
            False,
            Options(**_GEOMETRIC),
            horizon=2,
        ),
        Strategy(
            "F",
            "simple position-based heuristic",
            "HTN with geometric checks, the piece with the lowest y (nearest the catcher) first",
            LOWEST_Y,
            False,
            Options(**_GEOMETRIC),
        ),
    )
}

#: The letters, in order (``"ABCDEF"``).
LETTERS = "".join(STRATEGIES)


def get(letter: str) -> Strategy:
    """The strategy of a letter (case and surrounding blanks ignored).

    :raises UnknownStrategy: naming the letters there are.
    """
    key = str(letter).strip().upper()
    if key not in STRATEGIES:
        raise UnknownStrategy(
            f"unknown strategy {letter!r}: use one of {', '.join(STRATEGIES)} (paper section VI)"
        )
    return STRATEGIES[key]


def launch_doc() -> str:
    """The documentation of a launch file's ``strategy`` argument."""
    return f"{LETTERS[0]}..{LETTERS[-1]}, the strategies of the paper's section VI: " + "; ".join(
        f"{s.letter} {s.name}" for s in STRATEGIES.values()
    )


__all__ = [
    "Strategy",
    "STRATEGIES",
    "LETTERS",
    "UnknownStrategy",
    "get",
    "launch_doc",
    "RANDOM",
    "LEAST_ENTROPY",
    "LOWEST_COST",
    "LOWEST_Y",
]
