"""A fresh install has what the code imports: every third-party module imported by the package,
the entry points and the scripts is provided by a distribution that pyproject.toml declares
(the tests' own imports may come from the ``test`` extra as well)."""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = (REPO / "pyproject.toml").read_text()


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def declared(pyproject_text: str, extras: tuple[str, ...] = ()) -> set[str]:
    """The canonical distribution names of the base dependencies and the named extras."""
    project = tomllib.loads(pyproject_text)["project"]
    reqs = list(project["dependencies"])
    for extra in extras:
        reqs += project["optional-dependencies"][extra]
    return {_canonical(re.match(r"[A-Za-z0-9_.-]+", r).group(0)) for r in reqs}


def imported_modules(files: list[Path]) -> dict[str, set[str]]:
    """Top-level absolute imports of third-party modules -> the files that import them."""
    found: dict[str, set[str]] = {}
    for path in files:
        local = {p.stem for p in path.parent.glob("*.py")}  # scripts import their siblings
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top in sys.stdlib_module_names or top in local or top == "olaf":
                    continue
                found.setdefault(top, set()).add(str(path.relative_to(REPO)))
    return found


def undeclared(files: list[Path], allowed: set[str]) -> list[str]:
    """One line per imported module that no allowed distribution provides."""
    dists = packages_distributions()
    problems = []
    for module, where in sorted(imported_modules(files).items()):
        providers = {_canonical(d) for d in dists.get(module, [])}
        if not providers & allowed:
            have = ", ".join(sorted(providers)) or "no installed distribution"
            problems.append(f"{module} (from {have}) imported by {', '.join(sorted(where))}")
    return problems


def _code_files() -> list[Path]:
    return [
        *sorted((REPO / "src").rglob("*.py")),
        *sorted((REPO / "scripts").glob("*.py")),
        REPO / "train.py",
        REPO / "play.py",
    ]


def test_every_module_the_code_imports_is_a_declared_dependency():
    assert undeclared(_code_files(), declared(PYPROJECT)) == []


def test_every_module_the_tests_import_is_declared_with_the_test_extra():
    tests = sorted((REPO / "tests").glob("*.py"))
    assert undeclared(tests, declared(PYPROJECT, ("test",))) == []


def test_the_check_fails_when_a_dependency_is_dropped():
    """Without scipy in pyproject.toml, the LIPM module's import of scipy is reported."""
    without = re.sub(r'\n\s*"scipy[^"]*",[^\n]*', "", PYPROJECT)
    assert "scipy" not in declared(without)
    problems = undeclared(_code_files(), declared(without))
    assert any(p.startswith("scipy ") and "reference/lipm.py" in p for p in problems), problems


def test_test_tools_have_an_upper_bound():
    """A new major of pytest or ruff changes behaviour under the suite; it is let in by hand."""
    extra = tomllib.loads(PYPROJECT)["project"]["optional-dependencies"]["test"]
    for req in extra:
        assert "<" in req, f"{req}: give it the tested upper bound"


def test_every_package_under_src_is_in_the_wheel_list():
    listed = set(tomllib.loads(PYPROJECT)["tool"]["setuptools"]["packages"])
    found = {
        ".".join(p.parent.relative_to(REPO / "src").parts)
        for p in (REPO / "src" / "olaf").rglob("__init__.py")
    }
    assert found <= listed, f"add to [tool.setuptools] packages: {sorted(found - listed)}"


def test_a_built_wheel_installed_in_a_fresh_venv_has_its_tasks_robot_and_trains(tmp_path):
    """Not editable: the wheel alone, run from another folder. Its dependencies come from this
    environment (a .pth to its site-packages; no package of this checkout is on the path)."""
    import subprocess
    import sysconfig

    def sh(*cmd, cwd=tmp_path, env=None, timeout=600):
        out = subprocess.run(
            [str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
        )
        assert out.returncode == 0, (cmd, out.stdout[-2000:], out.stderr[-3000:])
        return out.stdout

    sh(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", tmp_path / "dist", REPO)
    (wheel,) = (tmp_path / "dist").glob("olaf_rl-*.whl")
    venv = tmp_path / "venv"
    sh(sys.executable, "-m", "venv", venv)
    python = venv / "bin" / "python"
    site = sh(python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])").strip()
    Path(site, "outer.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    sh(python, "-m", "pip", "install", "-q", "--no-deps", "--no-index", wheel)

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = sh(python, "-c", "import olaf.paths as p; print(p.ENVS_DIR)", cwd=elsewhere)
    assert where.strip().startswith(site), where  # the wheel's copy, not this checkout's
    assert "PD holds stand" in sh(python, "-m", "olaf.robot", cwd=elsewhere)
    import os

    env = {**os.environ, "OLAF_CACHE": str(REPO / "robots" / "olaf" / "cache")}
    out = sh(
        venv / "bin" / "olaf-train", "task=olaf_stand", "runner.max_iterations=1",
        "sim.num_envs_cpu=2", f"log_root={elsewhere / 'runs'}", cwd=elsewhere, env=env,
    )  # fmt: skip
    assert "finished after iteration 1/1" in out and "olaf-play" in out, out
    assert list((elsewhere / "runs" / "olaf_stand").glob("*/model_1.pt"))


def import_graph(root: Path) -> dict[str, set[str]]:
    """olaf module -> the olaf modules it imports, function-local imports included (a cycle
    hidden in a function is still a cycle); ``from pkg import mod`` counts as importing mod."""
    files = {
        ".".join(p.relative_to(root).with_suffix("").parts).removesuffix(".__init__"): p
        for p in root.rglob("*.py")
    }
    graph = {}
    for name, path in files.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                subs = {f"{node.module}.{a.name}" for a in node.names} & files.keys()
                deps |= subs if len(subs) == len(node.names) else subs | {node.module}
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names}
        graph[name] = (deps & files.keys()) - {name}
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while not group or group[-1] != v:
                group.append(stack.pop())
                on_stack.discard(group[-1])
            if len(group) > 1:
                out.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_package_has_no_import_cycles():
    assert import_cycles(import_graph(REPO / "src")) == []
    # the check sees one when there is one
    graph = import_graph(REPO / "src")
    graph["olaf.config"] = graph["olaf.config"] | {"olaf.env"}
    assert any("olaf.config" in c and "olaf.env" in c for c in import_cycles(graph))


# Third-party packages a function may import when it runs rather than when its module loads:
# heavy, optional, or needed by one command only. Any other import, and every import of an olaf
# module, belongs at the top of its module (a local olaf import hides a cycle or a slow path).
LAZY_IMPORTS = {
    "matplotlib", "rerun", "onnx", "onnxruntime", "onnxscript", "tensorboard", "torch",
    "tensordict", "warp", "mujoco", "rsl_rl",
}  # fmt: skip


def function_local_imports(root: Path) -> list[str]:
    """'file:line module' of every import inside a function body that is neither the standard
    library's nor in LAZY_IMPORTS."""
    found = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom):
                    names = [node.module or "."] if node.level == 0 else ["."]
                elif isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                else:
                    continue
                for name in names:
                    top = name.split(".")[0]
                    if top in sys.stdlib_module_names or top in LAZY_IMPORTS:
                        continue
                    found.append(f"{path.relative_to(root)}:{node.lineno} {name}")
    return sorted(set(found))


def test_no_function_imports_an_olaf_module():
    assert function_local_imports(REPO / "src") == []


def test_the_local_import_check_sees_one(tmp_path):
    (tmp_path / "m.py").write_text("def f():\n    from olaf.env import make_env\n    import json\n")
    assert function_local_imports(tmp_path) == ["m.py:2 olaf.env"]


MAX_MODULE_LINES = 500  # each module one job: a file past this is doing several


def test_no_module_is_over_500_lines():
    long = {
        str(p.relative_to(REPO)): n
        for p in (REPO / "src" / "olaf").rglob("*.py")
        if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES
    }
    assert long == {}
