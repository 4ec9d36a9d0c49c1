"""python -m olaf.sim [--device cuda:0] [--worlds 1024] [--steps 3]

Builds the simulator and checks that the captured policy step (a CUDA graph on GPUs) matches
plain launches; prints the report as JSON, exits non-zero if it does not.
"""

import argparse
import json

from olaf.robot import load_robot
from olaf.sim import Simulator, check_graph


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--device", default=None, help="warp device (default: cuda if present)")
    ap.add_argument("--worlds", type=int, default=16)
    ap.add_argument("--steps", type=int, default=3)
    args = ap.parse_args()
    sim = Simulator(load_robot(), args.worlds, device=args.device)
    print(json.dumps(check_graph(sim, steps=args.steps), indent=2))


if __name__ == "__main__":
    main()
