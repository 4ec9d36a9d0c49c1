"""The shipped policies meet issue 7's floors in simulation, measured by ``olaf.eval tracking``.

The floors: mean absolute tracking error over all backbone joints at most the paper's hardware
figures (standing 3.87 deg, walking 4.02 deg), no fall across the command range, and a walking
torso velocity within 0.1 m/s of the command on average. CI runs a short version (half a
simulated minute on two worlds, which also catches a change to the simulation or observations
that breaks the shipped policies); ``python -m pytest -m slow`` runs the issue's protocol (5 min
on 4 worlds, then the pushes).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import REPO

from olaf.eval.tracking import PAPER, SPEED_FLOOR_M_S
from olaf.paths import POLICY_DIR


def evaluate(tmp_path, task: str, *options: str) -> dict:
    policy = POLICY_DIR / f"{task}.pt"
    if not policy.exists():
        pytest.skip(f"no {task} policy shipped")
    out_json = tmp_path / f"{task}.json"
    cmd = [sys.executable, "-m", "olaf.eval", "tracking", str(policy), *options]
    cmd += ["--json", str(out_json), "--no-figure"]
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    (result,) = json.loads(out_json.read_text())["runs"]
    return result


def assert_floors(result: dict) -> None:
    kind = result["kind"]
    assert result["falls"] == 0, result["fall_commands"]
    assert result["tracking"]["mean_deg"] <= PAPER[kind][0], result["tracking"]
    if kind == "walk":
        assert result["velocity"]["speed_error_mean_m_s"] <= SPEED_FLOOR_M_S


@pytest.mark.parametrize("task", ["olaf_stand", "olaf_walk"])
def test_the_shipped_policy_tracks_within_the_paper_and_does_not_fall(tmp_path, task):
    short = ["--minutes", "0.5", "--worlds", "2", "--push-minutes", "0"]
    assert_floors(evaluate(tmp_path, task, *short))


@pytest.mark.slow
@pytest.mark.parametrize("task", ["olaf_stand", "olaf_walk"])
def test_the_shipped_policy_meets_the_floors_over_five_minutes_and_survives_pushes(tmp_path, task):
    result = evaluate(tmp_path, task, "--minutes", "5", "--worlds", "4", "--push-minutes", "2")
    assert_floors(result)
    # the pushes are documented, not floored: some survive (paper-style 90-150 N for 0.1 s)
    assert result["pushes"]["survived"] > 0, result["pushes"]
