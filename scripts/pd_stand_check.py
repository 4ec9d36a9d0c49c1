"""How long does the PD alone hold the standing reference? The part of balance a policy must add.

    python scripts/pd_stand_check.py [--seconds 10] [--worlds 4]

Steps the olaf_stand task with the action that makes the PD targets the reference joints
(a = (q_hat - q_default) / scale: no feedback beyond the PD), in the evaluation setting
(``olaf.eval.common.eval_task``: randomization, pushes and disturbance forces off) and with no
start noise, for g_t at its nominal value and at each end of each
dimension's range, and prints when each case first falls (prints a table; ~1 min on 2 cores).
"""

from __future__ import annotations

import argparse

import torch

NO_START_NOISE = [
    "reset.joint_pos_noise=0",
    "reset.joint_vel_noise=0",
    "reset.root_vel_noise=0",
]
NOMINAL_HEIGHT = 0.37


def cases(ranges: dict[str, list[float]]) -> list[tuple[str, dict[str, float]]]:
    out = [("nominal", {})]
    for name, (low, high) in ranges.items():
        out += [(f"{name} {low:+.2f}", {name: low}), (f"{name} {high:+.2f}", {name: high})]
    return out


def first_fall_s(g: dict[str, float], seconds: float, worlds: int) -> float | None:
    from olaf.env import OlafEnv
    from olaf.eval.common import eval_task
    from olaf.tasks import load_task

    names = list(load_task("olaf_stand").commands.ranges)
    fixed = []
    for name in names:
        v = g.get(name, NOMINAL_HEIGHT if name == "torso_height" else 0.0)
        fixed.append(f"commands.ranges.{name}=[{v},{v}]")
    cfg = eval_task(load_task("olaf_stand", NO_START_NOISE + fixed), seconds)
    env = OlafEnv(cfg, num_envs=worlds, device="cpu")
    for i in range(int(seconds / env.dt)):
        _, _, terminated, _, _ = env.step(env.reference_action())
        if terminated.any():
            return (i + 1) * env.dt
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--worlds", type=int, default=4)
    args = ap.parse_args()
    from olaf.tasks import load_task

    ranges = dict(load_task("olaf_stand").commands.ranges)
    print("| g_t (others nominal) | first fall (s) |\n| --- | --- |")
    with torch.inference_mode():
        for label, g in cases(ranges):
            t = first_fall_s(g, args.seconds, args.worlds)
            fall = f"none in {args.seconds:.0f} s" if t is None else f"{t:.2f}"
            print(f"| {label} | {fall} |", flush=True)


if __name__ == "__main__":
    main()
