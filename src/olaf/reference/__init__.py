"""Animation references: path frame, heel-toe walk cycle, standing poses, leg IK and the batched
interpolating generator x_t = f(p_PF, g_t[, phi_t]) (paper, "Animation Reference").

Offline (``library``): a stylized heel-toe walk whose torso follows the periodic LIPM solution and
standing poses, solved by whole-body IK on the MuJoCo model over a grid of control inputs and
cached to ``robots/olaf/cache``. Online (``generator``): multilinear interpolation on any torch
device plus path-frame alignment. ``path_frame``: the frame's batched update and helpers.
"""

from olaf.reference import path_frame
from olaf.reference.generator import (
    GridInterpolator,
    Reference,
    StandGenerator,
    WalkGenerator,
)
from olaf.reference.library import (
    GeneratorError,
    ReferenceLibrary,
    build_library,
    cache_file,
    load_library,
    solve_walk_command,
    summary,
)
from olaf.reference.params import ReferenceParams, load_reference_params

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
