"""Shared, session-scoped fixtures: compiled models and simulators are expensive, tests share them.

A test that changes a shared simulator puts it back (see ``fresh_sim2`` in test_sim.py).
"""

import pytest

from olaf.robot import load_robot


@pytest.fixture(scope="session")
def robot():
    """The compiled Olaf model with params.yaml applied (read-only: shared by all tests)."""
    return load_robot()


@pytest.fixture(scope="session")
def sim2(robot):
    """Two Olaf worlds on Warp's CPU device, standing in the ``stand`` keyframe."""
    from olaf.sim import Simulator

    return Simulator(robot, 2, device="cpu")
