"""Batched MuJoCo-Warp simulation of Olaf with the actuator pipeline in the substep loop."""

import olaf.warp_log  # noqa: F401  (Warp quiet before any kernel module loads)
from olaf.sim.buffers import SimulationOverflowError  # noqa: E402
from olaf.sim.fields import DEFAULT_RANDOMIZED, MODEL_FIELDS  # noqa: E402
from olaf.sim.graph_check import check_graph  # noqa: E402
from olaf.sim.simulator import Simulator, default_device  # noqa: E402
from olaf.sim.views import SimViews, StepAccumulators  # noqa: E402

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
