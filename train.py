"""Train an Olaf policy with PPO: ``python train.py task=olaf_walk [dotted.key=value ...]``.

See docs/training.md (keys, resume, ablations, multi-GPU with torchrun).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "src"))

from olaf.rl.train import cli  # noqa: E402

if __name__ == "__main__":
    sys.exit(cli())
