"""What every benchmark shares: the machine's description and the JSON file, written after each
row so that a run cut short (a device call's time limit) still leaves what it measured."""

from __future__ import annotations

import argparse
import gc
import json
import platform
import time
from collections.abc import Callable, Iterable
from pathlib import Path

import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp

from olaf.files import write_text


def device_meta(device: str) -> dict:
    """Device, its name, the software versions and the host: what a reader needs to compare."""
    cuda = device.startswith("cuda")
    name = torch.cuda.get_device_name(torch.device(device)) if cuda else wp.get_device("cpu").name
    return {
        "device": device,
        "device_name": name,
        "cpu": platform.processor() or platform.machine(),
        "warp": wp.__version__,
        "mujoco_warp": getattr(mjw, "__version__", "unknown"),
        "torch": torch.__version__,
        "host": platform.node(),
        "date": time.strftime("%Y-%m-%d"),
    }


def write_json(path: Path | None, meta: dict, rows: list[dict], key: str = "rows") -> None:
    if path is None:
        return
    write_text(path, json.dumps({"meta": meta, key: rows}, indent=2))


def run_rows(
    label: str,
    cases: Iterable[tuple],
    measure: Callable[..., dict],
    json_path: Path | None,
    meta: dict,
    key: str = "rows",
) -> list[dict]:
    """measure(*case) for each case, with a progress line before and the file rewritten after."""
    rows: list[dict] = []
    for case in cases:
        print(f"[{label}] {', '.join(map(str, case))} ...", flush=True)
        rows.append(measure(*case))
        write_json(json_path, meta, rows, key)
        # the row's environment is gone: give its memory back before the next row measures
        # the device's (Warp's memory pool may still hold some of it)
        gc.collect()
        if torch.cuda.is_available():
            torch.cuda.empty_cache()
    return rows


def task_parser(doc: str, warmup: int, prog: str | None = None):
    """The arguments of the per-task benchmarks (env, train): device, tasks, worlds, file."""
    ap = argparse.ArgumentParser(
        prog=prog, description=doc, formatter_class=argparse.RawTextHelpFormatter
    )
    ap.add_argument("--device", default=None, help="cpu or cuda:0 (default: cuda if present)")
    ap.add_argument("--tasks", nargs="+", default=["olaf_stand", "olaf_walk"])
    ap.add_argument("--worlds", type=int, nargs="+", default=None)
    ap.add_argument("--warmup", type=int, default=warmup)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument(
        "overrides",
        nargs="*",
        metavar="key=value",
        help="task config overrides for every row (sim.reset_by_mask=true, ...)",
    )
    return ap


def run_tasks(
    label: str, args, device: str, worlds, measure, print_table, variants=None
) -> list[dict]:
    """measure(task, worlds[, variant]) over the tasks, world counts (and variants), then the
    table and the file."""
    meta = device_meta(device)
    if args.overrides:
        meta["overrides"] = list(args.overrides)
    cases = [(task, n) for task in args.tasks for n in worlds]
    if variants is not None:
        cases = [(*c, v) for c in cases for v in variants]
    rows = run_rows(label, cases, measure, args.json, meta)
    print_table(rows, f"{device} ({meta['device_name']})")
    if args.json:
        print(f"wrote {args.json}")
    return rows


def solver_load(sim, steps: int = 10) -> dict:
    """What the current states cost the constraint solver, read after each of ``steps`` more
    simulator steps (host reads: run it outside any timed pass, and restore the state after).
    MuJoCo-Warp's solver loop runs until the slowest world has converged (or ``opt.iterations``),
    so on a GPU a substep costs the worst world's iterations, not the mean's. Iterations are
    those of each step's last substep."""
    d, n = sim.data, sim.num_worlds
    contacts, niter = [], []
    for _ in range(steps):
        sim.step()
        contacts.append(float(d.nacon.numpy()[0]) / n)
        niter.append(d.solver_niter.numpy().copy())
    its = np.stack(niter)
    cap = int(sim.model.opt.iterations)
    return {
        "contacts_per_world": float(np.mean(contacts)),
        "solver_iterations_mean": float(its.mean()),
        "solver_iterations_worst_world": float(its.max(axis=1).mean()),
        "solver_at_iteration_cap": float((its >= cap).mean()),
        "solver_iteration_cap": cap,
    }
