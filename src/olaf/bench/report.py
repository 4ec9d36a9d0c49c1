"""Benchmark rows -> Markdown tables: what the benchmarks print and what docs/performance.md
quotes are the same tables, made here.

    python -m olaf.bench.report docs/bench/physics_cuda.json       # print the table
    python -m olaf.bench.report --update docs/performance.md       # refill every marked table

A table in a document sits between ``<!-- bench:<file stem> -->`` and ``<!-- /bench -->``
(``<!-- bench:<file stem>:stages -->`` for the environment step's profile by stage);
``--update`` rewrites what is between them from ``docs/bench/<file stem>.json``.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

# The paper: 8192 worlds x 24 steps x 100k iterations in "about two days" on one RTX 4090
PAPER_STEPS_PER_S = 8192 * 24 * 100_000 / (2 * 86400)  # ~114k env steps/s end to end

MARKER = re.compile(
    r"(<!-- bench:(?P<name>[\w.-]+)(?P<stages>:stages)? -->\n)(?P<body>.*?)(<!-- /bench -->)", re.S
)


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def physics_table(data: dict) -> str:
    rows = [
        [
            f"{r['num_worlds']:,}",
            f"{r['bare_physics_steps_per_s']:,.0f}",
            f"{r['full_physics_steps_per_s']:,.0f}",
            f"{r['full_policy_steps_per_s']:,.0f}",
            f"{r['full_ms_per_policy_step']:.2f}",
            _pct(r["full_physics_steps_per_s"] / r["bare_physics_steps_per_s"]),
            f"{r['reference_ms']:.3f}" if "reference_ms" in r else "-",
            *_solver_cells(r.get("solver")),
        ]
        for r in data["results"]
    ]
    head = ["worlds", "bare physics steps/s", "full physics steps/s", "policy steps/s"]
    head += ["ms per policy step", "full / bare", "reference f ms"]
    return _table(head + SOLVER_HEAD, rows)


def _own(r: dict, full: str, bare: str, fmt) -> str:
    """'full / bare' of a row's own-state physics numbers (bare: rows measured since it was)."""
    if full not in r:
        return "-"
    return fmt(r[full]) + (f" / {fmt(r[bare])}" if bare in r else "")


def _ms(x: float) -> str:
    return f"{x:.2f}"


SOLVER_HEAD = ["contacts / world", "solver its: mean / worst world"]


def _solver_cells(solver: dict | None) -> list[str]:
    """``olaf.bench.common.solver_load``'s numbers, or dashes for rows measured before it."""
    if not solver:
        return ["-", "-"]
    its = f"{solver['solver_iterations_mean']:.1f} / {solver['solver_iterations_worst_world']:.1f}"
    return [f"{solver['contacts_per_world']:.1f}", its]


def env_table(data: dict) -> str:
    rows = [
        [
            r["task"],
            f"{r['num_worlds']:,}",
            "yes" if r.get("compiled") else "no",
            "yes" if r.get("cuda_graph") else "no",
            f"{r['bare_physics_steps_per_s'] / 12:,.0f}",
            f"{r['sim_policy_steps_per_s']:,.0f}",
            f"{r['env_steps_per_s']:,.0f}",
            f"{r['env_ms_per_step']:.2f}",
            _pct(r["env_over_physics_limit"]),
            _own(r, "sim_ms_on_env_states", "bare_ms_on_env_states", _ms),
            _own(r, "env_over_own_physics", "env_over_own_bare_physics", _pct),
            *_solver_cells(r.get("solver")),
            r.get("host_syncs_in_env_step") or "not checked",
        ]
        for r in data["rows"]
    ]
    head = ["task", "worlds", "compiled", "graph", "physics limit (bare / 12)", "sim steps/s"]
    head += ["env steps/s", "ms per step", "env / limit", "physics ms on its states: full / bare"]
    head += ["env / own physics: full / bare", *SOLVER_HEAD]
    return _table(head + ["host syncs in env.step"], rows)


def stages_table(data: dict, every_row: bool = False) -> str:
    """Profile by stage of the largest world count of each task (of every row: ``every_row``)."""
    out = []
    largest: dict[tuple, dict] = {}
    for r in data["rows"]:
        if r.get("cuda_graph"):
            continue  # one replay: no stages
        key = r["task"], r.get("compiled", False)
        if key not in largest or r["num_worlds"] > largest[key]["num_worlds"]:
            largest[key] = r
    profiled = [r for r in data["rows"] if not r.get("cuda_graph")]
    for r in profiled if every_row else largest.values():
        task, compiled = r["task"], r.get("compiled", False)
        total = sum(r["stages_ms"].values())
        launches = r.get("launches_per_step", {})
        rows = [
            [k, f"{v:.3f}", _pct(v / total), f"{launches[k]:.0f}" if k in launches else "-"]
            for k, v in sorted(r["stages_ms"].items(), key=lambda kv: -kv[1])
        ]
        how = ", compiled" if compiled else ""
        out.append(f"{task}, {r['num_worlds']:,} worlds{how} (ms per step, profiled pass):\n\n")
        out.append(_table(["stage", "ms", "share", "torch launches"], rows) + "\n")
    return "".join(out).rstrip("\n") + "\n"


def train_table(data: dict) -> str:
    rows = [
        [
            r["task"],
            f"{r['num_worlds']:,}",
            "yes" if r.get("compiled") else "no",
            "yes" if r.get("cuda_graph") else "no",
            f"{r['collect_s_per_iteration']:.3f}",
            f"{r['learn_s_per_iteration']:.3f}",
            f"{r['collect_steps_per_s']:,.0f}",
            f"{r['ppo_steps_per_s']:,.0f}",
            f"{r['ppo_steps_per_s'] / PAPER_STEPS_PER_S:.2f}",
            "-" if r["gpu_memory_used_gb"] is None else f"{r['gpu_memory_used_gb']:.1f}",
        ]
        for r in data["rows"]
    ]
    head = ["task", "worlds", "compiled", "graph", "collect s/it", "learn s/it"]
    head += ["collect steps/s", "PPO steps/s"]
    return _table(head + ["x paper (114k)", "GPU GiB"], rows)


def table_for(path: Path, stages: bool = False) -> str:
    """The table for a benchmark file, chosen by what its rows hold."""
    data = json.loads(Path(path).read_text())
    if "results" in data:
        return physics_table(data)
    rows = data.get("rows") or [{}]
    if "env_steps_per_s" in rows[0]:
        return stages_table(data) if stages else env_table(data)
    if "ppo_steps_per_s" in rows[0]:
        return train_table(data)
    raise ValueError(f"{path}: not a benchmark file of olaf.bench (physics, env or train)")


def update(doc: Path, bench_dir: Path) -> list[str]:
    """Refill every marked table of ``doc`` from ``bench_dir``; returns the names filled."""
    filled = []

    def fill(m: re.Match) -> str:
        src = bench_dir / f"{m.group('name')}.json"
        if not src.exists():
            raise FileNotFoundError(f"{doc}: a table wants {src}, which does not exist")
        filled.append(m.group("name") + (m.group("stages") or ""))
        return m.group(1) + table_for(src, stages=bool(m.group("stages"))) + m.group(5)

    doc.write_text(MARKER.sub(fill, doc.read_text()))
    return filled


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m olaf.bench.report",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    ap.add_argument("files", nargs="*", type=Path, help="benchmark JSON files to print")
    ap.add_argument("--update", type=Path, default=None, help="a document with marked tables")
    ap.add_argument("--bench-dir", type=Path, default=None, help="default: <doc dir>/bench")
    args = ap.parse_args(argv)
    try:
        for f in args.files:
            print(f"{f}:\n\n{table_for(f)}")
        if args.update is not None:
            names = update(args.update, args.bench_dir or args.update.parent / "bench")
            print(f"{args.update}: refilled {', '.join(names) or 'nothing (no markers)'}")
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
