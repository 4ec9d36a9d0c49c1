"""Export: ONNX (dynamic batch) and TorchScript give the torch policy's actions, with the
observation normalizer folded in and the metadata a deployment needs."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import trained_run
from tensordict import TensorDict


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """(torch actor, infos, exported files) of the trained walking policy."""
    from olaf.config import from_dict
    from olaf.rl.checkpoint import load_checkpoint
    from olaf.rl.export import export_policy, make_actor
    from olaf.train_cfg import TrainCfg

    run_dir, _ = trained_run(tmp_path_factory, "olaf_walk")
    _, data = load_checkpoint(run_dir / "model_2.pt")
    infos = data["infos"]
    dim = sum(n for _, n in infos["obs_layout"]["policy"])
    obs = TensorDict({"policy": torch.zeros(1, dim)}, batch_size=[1])
    actor = make_actor(obs, from_dict(TrainCfg, infos["config"]["train"]), infos["num_actions"])
    actor.load_state_dict(data["actor_state_dict"])
    actor.eval()
    files = export_policy(actor, infos, tmp_path_factory.mktemp("exported"))
    return actor, infos, files


def realistic_obs(actor, n: int, seed: int = 0) -> torch.Tensor:
    """Observations spread like the training data: the normalizer's mean and std."""
    g = torch.Generator().manual_seed(seed)
    norm = actor.obs_normalizer
    return norm._mean + norm._std * torch.randn(n, norm._mean.shape[1], generator=g)


def torch_actions(actor, obs: torch.Tensor) -> torch.Tensor:
    with torch.no_grad():
        return actor(TensorDict({"policy": obs}, batch_size=[obs.shape[0]]))


def test_the_normalizer_is_trained_so_folding_matters(exported):
    actor, _, _ = exported
    norm = actor.obs_normalizer
    assert int(norm.count) == 2 * 4 * 24  # two iterations of 4 worlds x 24 steps
    assert norm._mean.abs().max() > 0.1 and (norm._std - 1).abs().max() > 0.1


def test_torchscript_matches_torch(exported):
    from olaf.rl.export import read_torchscript

    actor, infos, files = exported
    module, meta = read_torchscript(files["torchscript"])
    for n in (1, 7, 64):
        obs = realistic_obs(actor, n)
        actions, targets = module(obs)
        ref = torch_actions(actor, obs)
        torch.testing.assert_close(actions, ref, atol=2e-5, rtol=1e-5)
        q0, scale = torch.tensor(meta["default_joint_pos"]), torch.tensor(meta["action_scale"])
        torch.testing.assert_close(
            targets, q0 + scale * ref.clamp(-meta["action_clip"], meta["action_clip"])
        )


def test_onnx_matches_torch_for_any_batch(exported, robot):
    ort = pytest.importorskip("onnxruntime")
    actor, infos, files = exported
    sess = ort.InferenceSession(str(files["onnx"]), providers=["CPUExecutionProvider"])
    (inp,) = sess.get_inputs()
    assert inp.name == "obs" and isinstance(inp.shape[0], str)  # a symbolic (dynamic) batch
    assert [o.name for o in sess.get_outputs()] == ["actions", "joint_targets"]
    # the PD targets from the training's own action mapping (the task config and the robot's
    # default pose, not the export's metadata): q_default + scale * clip(a), neck scaled apart
    task = infos["config"]["task"]["actions"]
    q0 = np.asarray(robot.default_joint_pos("backbone"), dtype=np.float32)
    scale = np.full(15, task["scale_legs"], dtype=np.float32)
    scale[[robot.groups["backbone"].index(j) for j in ("neck_pitch", "neck_yaw", "neck_roll")]] = (
        task["scale_neck"]
    )
    for n in (1, 5, 256):
        obs = realistic_obs(actor, n, seed=n)
        actions, targets = sess.run(None, {"obs": obs.numpy()})
        np.testing.assert_allclose(actions, torch_actions(actor, obs).numpy(), atol=2e-5, rtol=1e-5)
        expected = q0 + scale * np.clip(actions, -task["clip"], task["clip"])
        np.testing.assert_allclose(targets, expected, atol=1e-6, rtol=1e-6)
    # One self-contained file: no external weight files beside it.
    assert sorted(p.name for p in files["onnx"].parent.iterdir()) == [
        "policy.json",
        "policy.onnx",
        "policy.pt",
    ]


def test_metadata_describes_joints_gains_and_observations(exported, robot):
    from olaf.rl.export import read_onnx_metadata

    actor, infos, files = exported
    meta = read_onnx_metadata(files["onnx"])
    joints = robot.groups["backbone"]
    assert meta["joint_names"] == list(joints) and len(joints) == 15
    np.testing.assert_allclose(
        meta["default_joint_pos"], robot.default_joint_pos("backbone"), atol=1e-6
    )
    params = robot.actuator_params("backbone")
    np.testing.assert_allclose(meta["kp"], params["kp"])
    np.testing.assert_allclose(meta["kd"], params["kd"])
    assert meta["task"] == "olaf_walk" and meta["layout_hash"] == infos["layout_hash"]
    assert meta["policy_dt_s"] == pytest.approx(0.02)
    # Observation layout: consecutive offsets that add up to the network's input.
    terms = meta["observation_terms"]
    assert [t["name"] for t in terms] == [n for n, _ in infos["obs_layout"]["policy"]]
    assert all(
        b["offset"] == a["offset"] + a["size"] for a, b in zip(terms, terms[1:], strict=False)
    )
    assert terms[-1]["offset"] + terms[-1]["size"] == meta["observation_dim"] == actor.obs_dim
    joint_velocity = next(t for t in terms if t["name"] == "joint_velocity")
    assert joint_velocity["scale"] == pytest.approx(0.1)  # envs/common.yaml
    # The folded normalizer is recorded too (for readers of the raw numbers).
    assert meta["normalization_folded"] is True
    np.testing.assert_allclose(
        meta["normalizer_mean"], actor.obs_normalizer._mean[0].numpy(), rtol=1e-6
    )
    # TorchScript carries the same metadata.
    from olaf.rl.export import read_torchscript

    assert read_torchscript(files["torchscript"])[1] == meta


def test_the_export_carries_the_task_config_it_was_trained_with(exported):
    """The runtime rebuilds the observation from it: an override at training time (a thermal
    clip, a reference parameter) must reach the deployment, not today's YAML."""
    from types import SimpleNamespace

    from olaf.config import to_dict
    from olaf.rl.export import read_onnx_metadata
    from olaf.runtime.loop import task_config_of

    _, infos, files = exported
    meta = read_onnx_metadata(files["onnx"])
    assert meta["task_config"] == infos["config"]["task"]
    policy = SimpleNamespace(metadata=SimpleNamespace(raw=meta, task=meta["task"]))
    cfg = task_config_of(policy)
    assert to_dict(cfg) == infos["config"]["task"]
