"""Shared, session-scoped fixtures: compiled models and simulators are expensive, tests share them.

A test that changes a shared simulator puts it back (see ``fresh_sim2`` in test_sim.py).
"""

import subprocess
import sys
from pathlib import Path

import pytest

from olaf.robot import load_robot

REPO = Path(__file__).resolve().parents[1]
SMALL = ["sim.num_envs_cpu=4", "seed=0"]  # 4 worlds; the paper's 3 x 512 networks


def run(script: str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """One of the repo's scripts (train.py, play.py) in a subprocess, as a user runs it."""
    cmd = [sys.executable, str(REPO / script), *args]
    return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=timeout)


def trained_run(tmp_path_factory, task: str) -> tuple[Path, str]:
    """The session's 2-iteration run of ``task`` (a checkpoint after each iteration) and its
    console output; made once, shared by the training, play and export tests."""
    root = tmp_path_factory.getbasetemp() / "olaf_rl_runs"
    marker = root / f"{task}.run"
    if not marker.exists():
        out = run(
            "train.py",
            f"task={task}",
            "runner.max_iterations=2",
            "runner.save_interval=1",
            # every world ends an episode within the 48 steps (rsl-rl logs the episode curves,
            # Training/mean_reward, only once one has ended; falls alone would leave it to chance)
            "episode_length_s=0.6",
            f"log_root={root}",
            *SMALL,
        )
        assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
        (run_dir,) = (root / task).iterdir()
        marker.write_text(f"{run_dir}\n{out.stdout}")
    run_dir, stdout = marker.read_text().split("\n", 1)
    return Path(run_dir), stdout


@pytest.fixture(scope="session")
def robot():
    """The compiled Olaf model with params.yaml applied (read-only: shared by all tests)."""
    return load_robot()


@pytest.fixture(scope="session")
def sim2(robot):
    """Two Olaf worlds on Warp's CPU device, standing in the ``stand`` keyframe."""
    from olaf.sim import Simulator

    return Simulator(robot, 2, device="cpu")


def assert_one_line_error(out: subprocess.CompletedProcess, *needles: str) -> str:
    """Exit status 2, no traceback, the last stderr line is the message and has the needles."""
    assert out.returncode == 2, (out.returncode, out.stdout[-1500:], out.stderr[-3000:])
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    line = out.stderr.strip().splitlines()[-1]
    assert line.startswith("error: "), out.stderr
    for n in needles:
        assert n in line, (n, line)
    return line
