"""Watch a trained Olaf policy: ``python play.py <checkpoint or run dir> [key=value ...]``.

Logs the robot, its reference ghost and time series to rerun and exports the policy (ONNX,
TorchScript). ``python play.py --help`` lists the options; see docs/training.md.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "src"))

from olaf.rl.play import cli  # noqa: E402

if __name__ == "__main__":
    sys.exit(cli())
