"""train.py: PPO runs end to end on the CPU, writes a run directory, resumes, stops on Ctrl-C,
trains with two processes over gloo, and answers bad input with one line.

Each run is a subprocess, as a user runs it. The two short training runs are shared with
test_play.py and test_export.py through the session's base temp directory.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml
from conftest import REPO, SMALL, assert_one_line_error, run, trained_run


def tb_tags(run_dir: Path) -> set[str]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for f in run_dir.glob("events.out.tfevents.*"):
        acc = EventAccumulator(str(f))
        acc.Reload()
        tags |= set(acc.Tags()["scalars"])
    return tags


def load(path: Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=False)


@pytest.mark.parametrize("task", ["olaf_walk", "olaf_stand"])
def test_two_iterations_make_a_complete_run_directory(tmp_path_factory, task):
    run_dir, stdout = trained_run(tmp_path_factory, task)
    assert run_dir.parent.name == task

    # The resolved config of both halves, as run.
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert cfg["task"]["name"] == task and cfg["train"]["task"] == task
    assert cfg["train"]["runner"]["max_iterations"] == 2 and cfg["train"]["device"] == "cpu"
    assert cfg["train"]["actor"]["hidden_dims"] == [512, 512, 512]
    assert cfg["train"]["ppo"]["entropy_coef"] == 0.0 and cfg["train"]["ppo"]["desired_kl"] == 0.01

    # Checkpoints: every save_interval (1) iterations, named by iterations done; none half-written.
    assert sorted(p.name for p in run_dir.glob("model_*")) == ["model_1.pt", "model_2.pt"]
    data = load(run_dir / "model_2.pt")
    assert data["iter"] == 1 and data["infos"]["task"] == task
    assert data["infos"]["obs_layout"]["policy"][0][0] == "torso_position_path"
    assert len(data["infos"]["code_revision"]) >= 7

    # Console: one compact line per iteration.
    for it in (1, 2):
        line = next(ln for ln in stdout.splitlines() if f"] it {it}/2 " in ln)
        for field in (
            "steps/s",
            "return",
            "ep len",
            "track err",
            "deg",
            "vel err",
            "neck max",
            "ETA",
        ):
            assert field in line, line

    # Tensorboard: rsl-rl's curves, the per-term episode rewards and terminations, ours.
    tags = tb_tags(run_dir)
    assert {"Loss/value", "Training/mean_reward", "Performance/steps_per_second"} <= tags
    assert {
        "Metrics/tracking_error_deg",
        "Metrics/velocity_error_mps",
        "Temperature/neck_pitch",
        "Temperature/neck_max",
    } <= tags
    assert any(t.startswith("Episode_Reward/") for t in tags), sorted(tags)
    assert any(t.startswith("Episode_Termination/") for t in tags), sorted(tags)


def test_a_checkpoint_after_every_save_interval_iterations_and_at_the_end(tmp_path):
    # rsl-rl asks to save after 0-based iterations 0, 2, ... (1, 3, ... done); the files are
    # named by iterations done, so the periodic ones must come from our own schedule.
    out = run(
        "train.py", "task=olaf_stand", "runner.max_iterations=3", "runner.save_interval=2",
        "runner.num_steps_per_env=4", f"log_root={tmp_path}", *SMALL,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    (run_dir,) = (tmp_path / "olaf_stand").iterdir()
    assert sorted(p.name for p in run_dir.glob("model_*")) == ["model_2.pt", "model_3.pt"]
    assert (load(run_dir / "model_2.pt")["iter"], load(run_dir / "model_3.pt")["iter"]) == (1, 2)


def test_ctrl_c_saves_and_resume_continues_iteration_optimizer_normalizer(tmp_path):
    # Ctrl-C after the first iteration: the running one finishes, is saved, exit status 0.
    cmd = [sys.executable, str(REPO / "train.py"), "task=olaf_walk", f"log_root={tmp_path}", *SMALL]
    proc = subprocess.Popen(
        cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    lines, deadline = [], time.time() + 240
    try:
        for line in proc.stdout:
            lines.append(line)
            if "] it 1/" in line:
                proc.send_signal(signal.SIGINT)
                break
            assert time.time() < deadline, "".join(lines)
        rest, _ = proc.communicate(timeout=120)
    finally:
        proc.kill()
    text = "".join(lines) + rest
    assert proc.returncode == 0, text[-3000:]
    assert "no GPU: small CPU defaults" in text  # no runner.max_iterations given on a CPU
    assert "SIGINT: finishing this iteration" in text, text
    n = int(re.search(r"stopped after iteration (\d+)/\d+", text).group(1))  # 1 or 2: a race
    (run_dir,) = (tmp_path / "olaf_walk").iterdir()
    assert f"checkpoint {run_dir / f'model_{n}.pt'}" in text and not list(run_dir.glob("*.tmp*"))

    # As if the run had gone on two iterations past its checkpoint and been killed: in its log,
    # and in TensorBoard with a value at the step the resume logs again.
    from torch.utils.tensorboard import SummaryWriter

    with open(run_dir / "train.log", "a") as f:
        f.write(f" Learning iteration {n}/40 \n Learning iteration {n + 1}/40 \n")
    with SummaryWriter(str(run_dir)) as w:
        w.add_scalar("Loss/value", 99.0, n)

    # Resume from the run directory (its newest checkpoint) for one more iteration.
    out = run("train.py", f"resume={run_dir}", f"runner.max_iterations={n + 1}")
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"after iteration {n}" in out.stdout and f"] it {n + 1}/{n + 1} " in out.stdout
    assert "logged 2 iteration(s) past this checkpoint" in out.stdout, out.stdout
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir))
    acc.Reload()
    logged = [(e.step, e.value) for e in acc.Scalars("Loss/value")]
    assert [s for s, _ in logged] == list(range(n + 1)), logged
    assert 99.0 not in [v for _, v in logged], logged
    assert "] it 1/" not in out.stdout or n == 0  # nothing ran again
    before, after = load(run_dir / f"model_{n}.pt"), load(run_dir / f"model_{n + 1}.pt")
    assert (before["iter"], after["iter"]) == (n - 1, n)
    # The normalizer went on counting (a fresh one would hold one iteration: 4 worlds x 24 steps).
    key = "obs_normalizer.count"
    assert int(after["actor_state_dict"][key]) == int(before["actor_state_dict"][key]) + 4 * 24
    # Adam's step counters went on too: 5 epochs x 4 mini-batches more.
    steps = lambda d: int(next(iter(d["optimizer_state_dict"]["state"].values()))["step"])  # noqa: E731
    assert steps(after) == steps(before) + 5 * 4
    # The learning rate the adaptive schedule had reached is where the resumed run started.
    assert before["optimizer_state_dict"]["param_groups"][0]["lr"] > 0

    # No more iterations to do than done: a message, nothing trained.
    again = run(
        "train.py", f"resume={run_dir / f'model_{n + 1}.pt'}", f"runner.max_iterations={n + 1}"
    )
    assert again.returncode == 0 and "nothing to do" in again.stdout

    # Without Adam's moments (a run carried small, scripts/gpu_carry_run.py) it still resumes:
    # the moments start afresh, the learning rate goes on from where it was.
    from olaf.rl.checkpoint import without_optimizer_moments

    slim_dir = tmp_path / "slim" / run_dir.name
    slim_dir.mkdir(parents=True)
    (slim_dir / "config.yaml").write_text((run_dir / "config.yaml").read_text())
    torch.save(without_optimizer_moments(after), slim_dir / f"model_{n + 1}.pt")
    # (and on 2 worlds instead of 4, as a CPU start goes on at a GPU's world count)
    out = run(
        "train.py", f"resume={slim_dir}", f"runner.max_iterations={n + 2}", "sim.num_envs_cpu=2"
    )
    assert out.returncode == 0, out.stderr[-3000:]
    slim = load(slim_dir / f"model_{n + 2}.pt")
    assert steps(slim) == 5 * 4 and slim["iter"] == n + 1
    assert int(slim["actor_state_dict"][key]) == int(after["actor_state_dict"][key]) + 2 * 24
    # The record counts the environment steps of each session at its own world count.
    assert after["infos"]["train_env_steps"] == (n + 1) * 4 * 24
    assert slim["infos"]["train_env_steps"] == (n + 1) * 4 * 24 + 2 * 24


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_processes_over_gloo_train_one_policy(tmp_path):
    """The torchrun path of multi-GPU training, on the CPU: own worlds and seed per rank,
    averaged gradients (same weights everywhere), only rank 0 writes."""
    cmd = [
        sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2",
        f"--master_port={free_port()}", str(REPO / "train.py"), "task=olaf_walk",
        "runner.max_iterations=2", f"log_root={tmp_path}", "actor.hidden_dims=[64,64]",
        "critic.hidden_dims=[64,64]", *SMALL,
    ]  # fmt: skip
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "2 processes x 4 worlds on cpu" in out.stdout
    assert "all 2 ranks hold the same policy weights" in out.stdout
    assert out.stdout.count("] it 2/2 ") == 1  # rank 0 prints, rank 1 does not
    (run_dir,) = (tmp_path / "olaf_walk").iterdir()
    assert (run_dir / "model_2.pt").exists()
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert cfg["task"]["sim"]["seed"] == 0  # rank 0's worlds; rank 1 used seed + 1


# ---------------------------------------------------------------------------------------------
# Errors: one line each, exit status 2. None of these builds an environment unless it must.


def test_unknown_task_lists_the_tasks():
    out = run("train.py", "task=olaf_run")
    assert_one_line_error(out, "unknown task 'olaf_run'", "olaf_stand, olaf_walk")


def test_unknown_key_suggests_the_closest():
    out = run("train.py", "task=olaf_walk", "rewards.impact_reduktion.weight=0")
    assert_one_line_error(out, "unknown key", "did you mean: impact_reduction")


def test_wrong_type_names_key_and_type():
    assert_one_line_error(run("train.py", "sim.num_envs=many"), "'sim.num_envs' expects int")


@pytest.mark.parametrize(
    "override, needle",
    [
        (
            "ppo.learnin_rate=1e-4",
            "unknown key 'ppo.learnin_rate' (did you mean: learning_rate, critic_learning_rate?)",
        ),
        ("sed=3", "unknown key 'sed' (did you mean: seed?)"),  # neither a train nor a task key
        ("ppo.gamma=high", "'ppo.gamma' expects float"),
        ("runner.max_iterations=1.5", "'runner.max_iterations' expects int"),
        ("model.pt", "unexpected argument 'model.pt'"),
        ("device=tpu", "device=tpu: expected auto, cpu, cuda"),
        # right type, impossible value: refused when the configs are built, before any world
        ("runner.max_iterations=0", "runner.max_iterations=0: expected at least 1"),
        ("runner.max_iterations=-3", "runner.max_iterations=-3: expected at least 1"),
        ("ppo.gamma=1.5", "ppo.gamma=1.5: expected a discount in (0, 1]"),
        ("ppo.learning_rate=-1", "ppo.learning_rate=-1.0: expected a finite number > 0"),
        ("actor.hidden_dims=[]", "actor.hidden_dims=[]: expected one or more layer widths"),
        ("critic.activation=elo", "critic.activation='elo': expected one of elu,"),
        ("rewards.survival.weight=.nan", "rewards.survival.weight=nan: expected a finite number"),
        ("rewards.survival.weight=.inf", "rewards.survival.weight=inf: expected a finite number"),
        ("episode_length_s=0", "episode_length_s=0.0: expected a finite number > 0"),
        ("sim.num_envs_cpu=0", "sim.num_envs_cpu=0: expected at least 1"),
        ("sim.nconmax=0", "sim.nconmax=0: expected at least 1 (null: the model's)"),
        ("commands.ranges.vx=[-5,5]", "inside the reference grid [-0.2, 0.4] (reference.walk.vx)"),
        ("commands.ranges.neck_pitch=[0.4,-0.7]", "neck_pitch=[0.4, -0.7]: expected an ordered"),
        ("commands.resample_s=[0,1]", "commands.resample_s=[0.0, 1.0]: expected seconds > 0"),
        ("events.push_torso.interval_s=[3,1]", "push_torso.interval_s=[3.0, 1.0]: expected an"),
        ("thermal.clip=[85,70]", "thermal.clip=[85.0, 70.0]: expected an ordered pair"),
    ],
)
def test_more_config_errors_in_process(override, needle, capsys):
    from olaf.rl.train import cli

    assert cli(["task=olaf_walk", override]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and needle in err[0], err


def test_a_standing_task_is_held_to_its_own_grid():
    from olaf.config import ConfigError
    from olaf.tasks import load_task

    with pytest.raises(ConfigError, match=r"torso_height=\[0.3, 0.4\].*reference.stand.height"):
        load_task("olaf_stand", ["commands.ranges.torso_height=[0.3,0.4]"])
    # widening the grid with the command is the way to ask for more
    cfg = load_task(
        "olaf_stand",
        [
            "reference.stand.height=[0.3,0.35,0.37,0.385,0.4]",
            "commands.ranges.torso_height=[0.3,0.4]",
        ],
    )
    assert cfg.commands.ranges["torso_height"] == (0.3, 0.4)


def test_missing_checkpoint(tmp_path, capsys):
    assert_one_line_error(run("train.py", f"resume={tmp_path / 'nope.pt'}"), "checkpoint not found")
    from olaf.rl.train import cli

    assert cli([f"resume={tmp_path}"]) == 2  # a directory without checkpoints
    assert "no checkpoint (model_<n>.pt) in run directory" in capsys.readouterr().err


def test_corrupt_checkpoint(tmp_path_factory, tmp_path, capsys):
    src, _ = trained_run(tmp_path_factory, "olaf_walk")
    truncated = tmp_path / "model_2.pt"
    blob = (src / "model_2.pt").read_bytes()
    truncated.write_bytes(blob[: len(blob) // 2])  # a copy cut short
    assert_one_line_error(
        run("train.py", f"resume={truncated}"), "cannot read checkpoint", "corrupt"
    )
    foreign = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)  # a torch file, not ours
    from olaf.rl.train import cli

    assert cli([f"resume={foreign}"]) == 2
    assert "not an Olaf RL checkpoint" in capsys.readouterr().err


def test_checkpoint_of_the_other_task(tmp_path_factory):
    stand, _ = trained_run(tmp_path_factory, "olaf_stand")
    out = run("train.py", "task=olaf_walk", f"resume={stand}")
    assert_one_line_error(out, "trained on task 'olaf_stand', not 'olaf_walk'")


def test_a_run_resumes_on_this_machine_not_on_the_device_it_was_started_on(tmp_path_factory):
    # a run records its resolved device ("cpu" here); resumed on a GPU host it must go on there
    from olaf.rl.train import resolve_configs

    run_dir, _ = trained_run(tmp_path_factory, "olaf_stand")
    stored = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert stored["train"]["device"] == "cpu" and stored["task"]["sim"]["device"] == "cpu"
    task, train, _ = resolve_configs([f"resume={run_dir}"])
    assert train.device == "auto" and task.sim.device == "auto"
    task, train, _ = resolve_configs([f"resume={run_dir}", "device=cpu", "sim.device=cpu"])
    assert train.device == "cpu" and task.sim.device == "cpu"


def test_a_gpu_run_with_the_recorded_step_resumes_on_a_cpu_without_it():
    from olaf.rl.train import on_this_machine
    from olaf.sim import default_device
    from olaf.tasks import load_task

    gpu_run = load_task("olaf_stand", ["sim.cuda_graph=true", "sim.reset_by_mask=true"])
    here = on_this_machine(gpu_run)
    assert here.sim.cuda_graph == default_device().startswith("cuda")
