"""Olaf RL: the control side of the Olaf paper (Disney Research) in simulation.

The data folders (``envs/``, ``rewards/``, ``robots/``) live at the repository root, beside
``src/``; the package is installed in editable mode (``pip install -e .``) so it finds them.
Set ``OLAF_ROOT`` to point somewhere else.
"""

from olaf.paths import ENVS_DIR, REPO_ROOT, REWARDS_DIR, ROBOTS_DIR

__all__ = ["ENVS_DIR", "REPO_ROOT", "REWARDS_DIR", "ROBOTS_DIR"]
__version__ = "0.1.0"
