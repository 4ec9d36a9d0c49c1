"""Olaf RL: the control side of the Olaf paper (Disney Research) in simulation.

The data folders (``envs/``, ``rewards/``, ``robots/``, ``policies/``) live at the repository
root, beside ``src/``, where an editable install (``pip install -e .``) finds them; a wheel
carries them inside the package (``olaf.paths``). ``OLAF_ROOT`` points somewhere else.
"""

from olaf.paths import ENVS_DIR, REPO_ROOT, REWARDS_DIR, ROBOTS_DIR

__all__ = ["ENVS_DIR", "REPO_ROOT", "REWARDS_DIR", "ROBOTS_DIR"]
__version__ = "0.1.0"
