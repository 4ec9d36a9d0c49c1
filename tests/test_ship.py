"""Shipping a policy: the actor alone (no critic, no optimizer), its ONNX export and learning
curve, loadable by play.py like a checkpoint."""

from __future__ import annotations

import json

import numpy as np
import torch
from conftest import run, trained_run


def test_shipped_policy_is_the_actor_only_and_its_onnx_matches(tmp_path_factory, tmp_path):
    from olaf.rl.checkpoint import load_checkpoint
    from olaf.rl.export import actor_from_checkpoint
    from olaf.rl.ship import ship

    run_dir, _ = trained_run(tmp_path_factory, "olaf_walk")
    files = ship(run_dir, out_dir=tmp_path / "policies", figures=tmp_path / "figs", gpu="test")
    _, data = load_checkpoint(files["policy"])
    assert set(data) == {"actor_state_dict", "iter", "infos"}
    record = data["infos"]["training"]
    assert record["iterations"] == 2 and record["gpu"] == "test"
    # the training run recorded its own wall time and device (resumes add up)
    assert 0 < record["wall_s"] < 600 and data["infos"]["train_devices"] == ["cpu"]
    assert record["env_steps"] == 2 * 24 * data["infos"]["num_envs"] == 2 * 24 * 4
    # the shipped file is much smaller than the training checkpoint it came from
    assert files["policy"].stat().st_size < 0.3 * (run_dir / "model_2.pt").stat().st_size

    import onnxruntime as ort

    actor, obs = actor_from_checkpoint(data)
    sess = ort.InferenceSession(str(files[".onnx"]), providers=["CPUExecutionProvider"])
    got = sess.run(["actions"], {"obs": obs.numpy()})[0]
    from tensordict import TensorDict

    with torch.no_grad():
        want = actor(TensorDict({"policy": obs}, batch_size=[obs.shape[0]])).numpy()
    np.testing.assert_allclose(got, want, atol=1e-5)

    curve = json.loads(files["curve"].read_text())
    assert [it for it, _ in curve["tracking_error_deg"]] == [0, 1]
    assert set(curve) >= {"mean_return", "steps_per_s", "training"}
    assert files["figure"].stat().st_size > 1000


def test_shipping_an_earlier_checkpoint_stops_its_learning_curve_there(tmp_path_factory, tmp_path):
    # A run trained on past the checkpoint chosen for shipping: the curve is the shipped policy's.
    from olaf.rl.checkpoint import load_checkpoint
    from olaf.rl.ship import read_curve, ship

    run_dir, _ = trained_run(tmp_path_factory, "olaf_walk")
    earlier = run_dir / "model_1.pt"  # the first of the fixture's two checkpoints
    _, data = load_checkpoint(earlier)
    files = ship(earlier, out_dir=tmp_path / "policies")
    curve = json.loads(files["curve"].read_text())
    steps = [it for it, _ in curve["tracking_error_deg"]]
    assert steps and steps[-1] == int(data["iter"])
    assert read_curve(run_dir)["tracking_error_deg"][-1][0] > steps[-1]  # the run went on
    assert all(v[-1][0] <= steps[-1] for k, v in curve.items() if k != "training")
    assert curve["training"]["checkpoint"] == earlier.name


def test_play_runs_a_shipped_policy_without_writing_next_to_it(tmp_path_factory, tmp_path):
    from olaf.rl.ship import ship

    run_dir, _ = trained_run(tmp_path_factory, "olaf_stand")
    files = ship(run_dir, out_dir=tmp_path / "policies", figures=None)
    before = sorted(p.name for p in (tmp_path / "policies").iterdir())
    out = run(
        "play.py", str(files["policy"]), "--worlds", "1", "--seconds", "0.2", "--no-rerun",
    )  # fmt: skip
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    assert "falls" in out.stdout
    assert sorted(p.name for p in (tmp_path / "policies").iterdir()) == before


def test_play_names_the_missing_shipped_policy():
    from olaf.paths import POLICY_DIR

    if (POLICY_DIR / "olaf_walk_flat.pt").exists():
        return
    out = run("play.py", "olaf_walk_flat")
    assert out.returncode == 2
    assert "no policy shipped for olaf_walk_flat" in out.stderr
    assert "python train.py task=olaf_walk_flat" in out.stderr


def test_a_shipped_policy_is_not_resumed_or_shipped_again_and_runs_in_the_runtime(
    tmp_path_factory, tmp_path
):
    from olaf.rl.checkpoint import CheckpointError
    from olaf.rl.ship import ship

    run_dir, _ = trained_run(tmp_path_factory, "olaf_stand")
    files = ship(run_dir, out_dir=tmp_path / "policies", figures=None)
    out = run("train.py", f"resume={files['policy']}")
    assert out.returncode == 2 and "is a shipped policy" in out.stderr
    assert run_dir.name in out.stderr  # it names the run to resume instead
    try:
        ship(files["policy"], out_dir=tmp_path / "again")
        raise AssertionError("shipping a shipped policy must fail")
    except CheckpointError as e:
        assert "shipped already" in str(e)
    out = run(
        "play.py", str(files["policy"]), "--runtime", "--show", "idle", "--duration", "0.2"
    )  # fmt: skip
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    assert "ran 0.20 s of show" in out.stdout and "no stand policy given" not in out.stderr
    # the runtime runs exports, not checkpoints: given the shipped .pt it names the ONNX beside it
    from olaf.runtime.policy import Policy, PolicyError

    try:
        Policy.load(files["policy"])
        raise AssertionError("the runtime must not run a checkpoint")
    except PolicyError as e:
        assert "is a checkpoint" in str(e) and str(files[".onnx"]) in str(e)


def test_a_task_name_is_not_shadowed_by_a_folder_without_checkpoints(tmp_path, monkeypatch):
    from olaf.rl.checkpoint import CheckpointError, resolve_checkpoint

    monkeypatch.chdir(tmp_path)
    (tmp_path / "olaf_walk_flat").mkdir()  # e.g. runs/<task> itself, seen from runs/
    try:
        resolve_checkpoint("olaf_walk_flat")
    except CheckpointError as e:
        assert "no policy shipped for olaf_walk_flat" in str(e)
    else:
        from olaf.paths import POLICY_DIR

        assert (POLICY_DIR / "olaf_walk_flat.pt").exists()
