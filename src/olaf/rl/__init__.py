"""Reinforcement learning on the Olaf tasks with rsl-rl's PPO.

- ``vecenv``: ``OlafVecEnv``, OlafEnv as an rsl_rl VecEnv (policy / privileged critic groups).
- ``runner``: ``OlafRunner``, rsl-rl's OnPolicyRunner with atomic checkpoints, a compact
  console line, Ctrl-C handling and multi-process training on GPUs (NCCL) or the CPU (gloo).
- ``checkpoint``: checkpoint metadata (task, observation layout hash, code revision), loading
  with one-line errors.
- ``export``: ONNX (dynamic batch) and TorchScript exports with the normalizer folded in.
- ``train`` / ``play``: what ``train.py`` and ``play.py`` run.

Submodules import rsl-rl; set ``GIT_PYTHON_REFRESH=quiet`` first where no ``git`` is installed
(``train.py`` and ``play.py`` do).
"""

import os

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")
