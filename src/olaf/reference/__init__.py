"""Animation references: path frame, heel-toe walk cycle, standing poses, leg IK and the batched
interpolating generator x_t = f(p_PF, g_t[, phi_t]) (paper, "Animation Reference").

Offline: a stylized heel-toe walk whose torso follows the periodic LIPM solution
(``walk_solve``) and standing poses (``stand_solve``), solved by whole-body IK on the MuJoCo
model over a grid of control inputs (``build``) into a ``library`` and cached to
``robots/olaf/cache`` (``cache``). Online (``generator``): multilinear interpolation on any torch
device plus path-frame alignment. ``path_frame``: the frame's batched update and helpers.
"""

from olaf.reference import path_frame
from olaf.reference.build import build_library
from olaf.reference.cache import cache_file, load_library
from olaf.reference.generator import (
    GridInterpolator,
    Reference,
    StandGenerator,
    WalkGenerator,
)
from olaf.reference.library import GeneratorError, ReferenceLibrary, summary
from olaf.reference.params import ReferenceParams, load_reference_params
from olaf.reference.walk_solve import solve_walk_command

__all__ = [
    "GeneratorError",
    "GridInterpolator",
    "Reference",
    "ReferenceLibrary",
    "ReferenceParams",
    "StandGenerator",
    "WalkGenerator",
    "build_library",
    "cache_file",
    "load_library",
    "load_reference_params",
    "path_frame",
    "solve_walk_command",
    "summary",
]
