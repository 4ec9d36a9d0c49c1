"""Batched MuJoCo-Warp simulation of Olaf with the actuator pipeline in the substep loop."""

from olaf.sim.fields import DEFAULT_RANDOMIZED, MODEL_FIELDS
from olaf.sim.graph_check import check_graph
from olaf.sim.simulator import (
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
