"""The deployment loop's speed: one robot in C MuJoCo running a show, against the wall clock.

    python -m olaf.bench.runtime --json docs/bench/runtime_cpu.json     # the demo show, 20 s

Runs ``olaf.runtime``'s loop (the shipped ONNX policies where they exist, else the stand-ins)
unpaced, once plain for the real-time factor and once with its stage timer on for where a tick's
time goes. The floor (issue 35): at least 10x real time.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from olaf.bench.common import device_meta, run_rows
from olaf.runtime.joystick import ShowScript
from olaf.runtime.loop import Runtime, RuntimeOptions
from olaf.runtime.policy import Policy, shipped_onnx

FLOOR = 10.0  # x real time, one robot


def measure(show: str, seconds: float, warmup_s: float) -> dict:
    policies = {(p := Policy.load(f)).kind: p for f in shipped_onnx()}
    rt = Runtime(policies, source=ShowScript.load(show), options=RuntimeOptions())
    ticks, warm = round(seconds / rt.dt), round(warmup_s / rt.dt)

    def run(n: int) -> float:
        t0 = time.perf_counter()
        for _ in range(n):
            rt.tick()
        return time.perf_counter() - t0

    run(warm)
    wall = run(ticks)
    rt.reset()
    run(warm)
    rt.timer.enabled = True
    timed_wall = run(ticks)
    stages = rt.timer.mean_ms()
    return {
        "show": show,
        "seconds": ticks * rt.dt,
        "policies": sorted(policies),
        "stand_ins": rt.stand_ins,
        "wall_s": wall,
        "real_time_factor": ticks * rt.dt / wall,
        "ms_per_tick": 1e3 * wall / ticks,
        "stages_ms": stages,
        "stages_other_ms": 1e3 * timed_wall / ticks - sum(stages.values()),
        "fell": rt.fell,
    }


def print_table(row: dict) -> None:
    print(f"show {row['show']!r}, {row['seconds']:.0f} s, policies {row['policies']}")
    print("| stage | ms per tick |")
    print("| --- | --- |")
    for name, ms in sorted(row["stages_ms"].items(), key=lambda kv: -kv[1]):
        print(f"| {name} | {ms:.3f} |")
    print(f"| (outside the stages) | {row['stages_other_ms']:.3f} |")
    print(f"| **tick, timer off** | **{row['ms_per_tick']:.3f}** |")
    got = row["real_time_factor"]
    verdict = "met" if got >= FLOOR else "NOT met"
    print(f"real-time factor {got:.2f} x against the floor {FLOOR:.0f} x: {verdict}")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(
        prog="python -m olaf.bench.runtime",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("--show", default="demo", help="show name or file (olaf.runtime's --show)")
    ap.add_argument("--seconds", type=float, default=20.0, help="show time per pass")
    ap.add_argument("--warmup", type=float, default=0.5, help="show seconds before each pass")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    meta = {**device_meta("cpu"), "torch_threads": torch.get_num_threads()}
    (row,) = run_rows("runtime", [(args.show, args.seconds, args.warmup)], measure, args.json, meta)
    print_table(row)
    if args.json:
        print(f"wrote {args.json}")
    return row


if __name__ == "__main__":
    main()
