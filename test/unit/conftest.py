"""Fixtures shared by the unit tests (pytest finds them here): one PyBullet world of s1 per test
module that asks for ``world``, reset to its start for each test that asks for ``fresh``. A module
may define its own fixture of the same name instead."""

import pytest


@pytest.fixture(scope="module")
def world():
    from dual_arm_htn.sim.world import World  # only the modules that ask pay PyBullet's start-up

    w = World("s1_five_pieces", seed=0)
    yield w
    w.close()


@pytest.fixture
def fresh(world):
    world.reset("s1_five_pieces", 0)
    return world
