"""Every `python` command in the manual names an entry point that exists and parses its arguments.

The fenced shell blocks (```bash, ```sh, ```console) of README.md and docs/*.md (not
docs/studies/, whose commands are a record of what ran then) are read; a line continued with a
backslash is joined; each command of a line (split at &&, ||, ;, |) that starts with `python` is
kept. For `python -m <module>` the module must be found (importlib.util.find_spec), for
`python <script>.py` the file must exist. Each distinct entry point then runs `--help` once, in
parallel, if its source parses arguments (argparse, or a `--help` of its own as train.py's);
one that does not (`python -m olaf.robot` runs its check, `scripts/render_robot.py` redraws a
figure) is only compiled, since `--help` would run it. Placeholders (<run>, STAND_CKPT) sit in
the arguments, which are not run, so they need only a resolvable entry point.
"""

from __future__ import annotations

import importlib.util
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
FENCE = re.compile(r"^```(?:bash|sh|console)[ \t]*\n(.*?)^```", re.S | re.M)
PARSES_ARGS = ("argparse", "--help", "cli()")


def doc_files() -> list[Path]:
    return [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


def python_commands(text: str) -> list[str]:
    """The commands starting with `python` in the fenced shell blocks of a markdown text."""
    out = []
    for block in FENCE.findall(text):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.strip()
            if line.startswith("$ "):  # a console prompt
                line = line[2:]
            line = re.split(r"\s#", line, maxsplit=1)[0]  # a trailing comment
            for part in re.split(r"&&|\|\||;|\|", line):
                part = part.strip()
                if part.startswith(("python ", "python3 ")):
                    out.append(part)
    return out


def entry_point(command: str) -> tuple[str, str]:
    """("module", name) or ("script", path) of a `python ...` command."""
    words = shlex.split(command, posix=True)
    args = words[1:]
    while args and args[0].startswith("-") and args[0] != "-m":  # python -u, -X ...
        args = args[1:]
    if len(args) >= 2 and args[0] == "-m":
        return "module", args[1]
    if args and args[0].endswith(".py"):
        return "script", args[0]
    raise ValueError(f"{command!r}: neither `python -m <module>` nor `python <script>.py`")


def source_of(kind: str, name: str) -> Path:
    """The file an entry point runs; AssertionError naming it where there is none."""
    if kind == "script":
        path = REPO / name
        assert path.is_file(), f"script {name} does not exist"
        return path
    try:
        spec = importlib.util.find_spec(name)
    except ModuleNotFoundError:
        spec = None
    assert spec is not None, f"module {name} does not exist"
    if spec.submodule_search_locations:  # a package runs its __main__
        main = importlib.util.find_spec(f"{name}.__main__")
        assert main is not None, f"package {name} has no __main__"
        spec = main
    assert spec.origin and Path(spec.origin).is_file(), f"module {name} has no source"
    return Path(spec.origin)


def entry_points() -> dict[tuple[str, str], list[str]]:
    """Each distinct entry point of the manual and the doc lines that use it."""
    found: dict[tuple[str, str], list[str]] = {}
    for path in doc_files():
        for command in python_commands(path.read_text()):
            found.setdefault(entry_point(command), []).append(f"{path.name}: {command}")
    return found


def check_help(kind: str, name: str) -> str | None:
    """None if the entry point exists and its --help works (or it compiles, where --help
    would run it); otherwise what is wrong."""
    try:
        source = source_of(kind, name)
    except AssertionError as e:
        return str(e)
    text = source.read_text()
    if not any(key in text for key in PARSES_ARGS):
        try:
            compile(text, str(source), "exec")
        except SyntaxError as e:
            return f"{name}: {e}"
        return None
    cmd = [sys.executable, *(["-m", name] if kind == "module" else [str(REPO / name)]), "--help"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120)
    if proc.returncode != 0 or "usage" not in (proc.stdout + proc.stderr).lower():
        return f"{' '.join(cmd[1:])}: exit {proc.returncode}\n{(proc.stdout + proc.stderr)[-800:]}"
    return None


def test_parser_finds_commands_and_fails_on_a_missing_entry_point():
    doc = (
        "text\n```bash\npip install -e . && python train.py task=olaf_walk   # comment\n"
        "python -m olaf.eval tracking \\\n    STAND_CKPT WALK_CKPT\n"
        "python -m olaf.no_such_module --x\npython scripts/no_such_script.py <run>\n```\n"
        "```python\npython -m ignored_not_shell\n```\n"
    )
    commands = python_commands(doc)
    assert commands == [
        "python train.py task=olaf_walk",
        "python -m olaf.eval tracking      STAND_CKPT WALK_CKPT",
        "python -m olaf.no_such_module --x",
        "python scripts/no_such_script.py <run>",
    ]
    points = [entry_point(c) for c in commands]
    assert points[1] == ("module", "olaf.eval")
    assert "does not exist" in check_help(*points[2])
    assert "does not exist" in check_help(*points[3])
    with pytest.raises(ValueError):
        entry_point("python -c 'print(1)'")


def test_every_documented_command_has_a_working_entry_point():
    points = entry_points()
    assert ("script", "train.py") in points and ("module", "olaf.eval") in points
    with ThreadPoolExecutor(max_workers=4) as pool:
        results = dict(zip(points, pool.map(lambda p: check_help(*p), points), strict=True))
    failures = [
        f"{problem}\n  used by: {'; '.join(points[p][:3])}"
        for p, problem in results.items()
        if problem is not None
    ]
    assert not failures, "\n".join(failures)
