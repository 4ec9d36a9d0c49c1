"""Batched MuJoCo-Warp simulation of Olaf with the actuator pipeline in the substep loop."""

import os

import warp as wp

# Warp announces every kernel module it loads (hundreds for MuJoCo-Warp); progress output of our
# own is what a user should see. OLAF_WARP_VERBOSE=1 brings Warp's messages back.
wp.config.quiet = os.environ.get("OLAF_WARP_VERBOSE", "0") != "1"

from olaf.sim.fields import DEFAULT_RANDOMIZED, MODEL_FIELDS  # noqa: E402
from olaf.sim.graph_check import check_graph  # noqa: E402
from olaf.sim.simulator import (  # noqa: E402
    SimulationOverflowError,
    Simulator,
    SimViews,
    StepAccumulators,
    default_device,
)

__all__ = [
    "DEFAULT_RANDOMIZED",
    "MODEL_FIELDS",
    "SimViews",
    "SimulationOverflowError",
    "Simulator",
    "StepAccumulators",
    "check_graph",
    "default_device",
]
