"""Output of the experiments: console tables, JSON files, figures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from olaf.files import atomic_path, write_text

# Beside the JSON, under the working directory's runs/: a figure for the docs is asked for by
# name (--figure docs/figures/...), so a rerun never overwrites a tracked one by default.
JSON_DIR = Path("runs") / "eval"
FIGURES_DIR = JSON_DIR


def default_json(experiment: str) -> Path:
    return JSON_DIR / f"{experiment.replace('-', '_')}.json"


def default_figure(name: str) -> Path:
    return FIGURES_DIR / f"eval_{name}.png"


def _cell(v) -> str:
    if isinstance(v, float | np.floating):
        if not math.isfinite(v):
            return "-"
        a = np.abs(v)
        if a != 0 and (a < 1e-3 or a >= 1e5):
            return f"{v:.3g}"
        return f"{v:.4g}" if a < 1 else f"{v:.2f}" if a < 1000 else f"{v:.0f}"
    return str(v)


def format_table(header: list[str], rows: list[list], title: str = "") -> str:
    """A plain-text table (markdown pipes, so it pastes into docs/results.md)."""
    cells = [[_cell(c) for c in r] for r in rows]
    width = [max(len(h), *(len(r[i]) for r in cells)) for i, h in enumerate(header)]
    line = lambda r: "| " + " | ".join(c.ljust(w) for c, w in zip(r, width, strict=True)) + " |"  # noqa: E731
    out = [f"## {title}"] if title else []
    out += [line(header), "|" + "|".join("-" * (w + 2) for w in width) + "|"]
    out += [line(r) for r in cells]
    return "\n".join(out)


def jsonable(obj):
    """Numbers, lists and dicts only (numpy and torch values converted, arrays dropped to
    lists, non-finite floats to null)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "detach"):
        obj = obj.detach().cpu().numpy()
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.integer | np.bool_):
        return obj.item()
    if isinstance(obj, float | np.floating):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(result: dict, path: str | Path | None) -> Path:
    path = write_text(
        Path(path) if path else default_json(result["experiment"]),
        json.dumps(jsonable(result), indent=1),
    )
    print(f"json: {path}")
    return path


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path | None, name: str) -> Path:
    plt = pyplot()
    path = Path(path) if path else default_figure(name)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=130, format=path.suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
    return path
