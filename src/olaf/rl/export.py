"""Export the trained actor: ONNX (dynamic batch) and TorchScript, both self-describing.

The exported graph takes the raw policy observation (the ``policy`` group as the environment
computes it, noise aside) and returns the action a_t and the backbone joint position targets
q_default + action_scale * clip(a_t) that the PD loops track. The running observation
normalizer is folded into the first linear layer, so nothing else is needed at run time. The
metadata (ONNX ``metadata_props``, TorchScript ``extra_files``) holds the joint names and order,
default pose, action scale, PD gains, the observation layout with each term's scale, and the
normalizer's mean and std.
"""

from __future__ import annotations

import contextlib
import copy
import json
import logging
import warnings
from pathlib import Path

import torch
from torch import nn

from olaf.config import from_dict
from olaf.files import atomic_path, make_dir, write_text
from olaf.train_cfg import TrainCfg, rsl_rl_dict

METADATA_FILE = "metadata.json"


def make_actor(obs, train_cfg, num_actions: int):
    """rsl-rl's actor for observations ``obs`` (TensorDict with a ``policy`` group)."""
    from rsl_rl.models import MLPModel

    cfg = dict(rsl_rl_dict(train_cfg)["actor"])
    cfg.pop("class_name")
    return MLPModel(obs, {"actor": ["policy"]}, "actor", num_actions, **cfg)


def load_actor(data: dict, obs, num_actions: int):
    """The actor of a checkpoint dict, its weights loaded, for observations ``obs``."""
    train_cfg = from_dict(TrainCfg, data["infos"]["config"]["train"])
    actor = make_actor(obs, train_cfg, num_actions)
    actor.load_state_dict(data["actor_state_dict"])
    return actor.eval()


def actor_from_checkpoint(data: dict, samples: int = 64):
    """(actor, sample observations) from a checkpoint dict alone, no environment: the policy
    group's size comes from the stored observation layout, and the samples are drawn around the
    normalizer's running mean and std (what the policy saw in training) for export checks."""
    from tensordict import TensorDict

    infos = data["infos"]
    dim = sum(int(n) for _, n in infos["obs_layout"]["policy"])
    layout = TensorDict({"policy": torch.zeros(1, dim)}, batch_size=[1])
    actor = load_actor(data, layout, infos["num_actions"])
    g = torch.Generator().manual_seed(0)
    obs = torch.randn(samples, dim, generator=g)
    norm = actor.obs_normalizer
    if not isinstance(norm, nn.Identity):
        obs = norm.mean.cpu() + norm.std.cpu() * obs
    return actor, obs


def fold_normalizer(actor) -> nn.Sequential:
    """The actor's MLP with (x - mean) / (std + eps) merged into its first linear layer."""
    mlp = copy.deepcopy(actor.mlp).cpu().float()
    norm = actor.obs_normalizer
    if isinstance(norm, nn.Identity):
        return mlp
    first = mlp[0]
    inv = 1.0 / (norm.std.cpu().float() + norm.eps)
    mean = norm.mean.cpu().float()
    with torch.no_grad():
        w = first.weight * inv[None, :]  # W diag(1/s)
        first.bias.copy_(first.bias - w @ mean)  # b - W diag(1/s) m
        first.weight.copy_(w)
    return mlp


class ExportedPolicy(nn.Module):
    """obs -> (actions, joint position targets); deterministic (the Gaussian's mean)."""

    def __init__(self, actor, q_default, action_scale, action_clip: float):
        super().__init__()
        self.mlp = fold_normalizer(actor)
        self.register_buffer("q_default", torch.as_tensor(q_default, dtype=torch.float32).cpu())
        self.register_buffer(
            "action_scale", torch.as_tensor(action_scale, dtype=torch.float32).cpu()
        )
        self.action_clip = float(action_clip)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        actions = self.mlp(obs)
        clipped = torch.clamp(actions, -self.action_clip, self.action_clip)
        # torch types a buffer read as an attribute as Tensor | Module (Module.__getattr__)
        return actions, self.q_default + self.action_scale * clipped  # type: ignore[operator]


def policy_metadata(infos: dict, actor) -> dict:
    """Everything a deployment needs besides the weights (JSON-serializable)."""
    task_cfg = infos["config"]["task"]
    layout, offset, terms = infos["obs_layout"]["policy"], 0, []
    obs_cfg = task_cfg["observations"]["policy"]["terms"]
    for name, size in layout:
        t = obs_cfg.get(name, {})
        terms.append(
            {
                "name": name,
                "size": size,
                "offset": offset,
                "scale": t.get("scale", 1.0),
                "clip": t.get("clip"),
            }
        )
        offset += size
    norm = actor.obs_normalizer
    has_norm = not isinstance(norm, nn.Identity)
    return {
        "task": infos["task"],
        "task_config": task_cfg,  # as trained: the runtime rebuilds its observation from it
        "kind": infos["kind"],
        "code_revision": infos["code_revision"],
        "layout_hash": infos["layout_hash"],
        "policy_dt_s": infos["robot"]["dt"],
        "joint_names": infos["robot"]["joint_names"],
        "default_joint_pos": infos["robot"]["default_joint_pos"],
        "action_scale": infos["robot"]["action_scale"],
        "action_clip": task_cfg["actions"]["clip"],
        "kp": infos["robot"]["kp"],
        "kd": infos["robot"]["kd"],
        "tau_max": infos["robot"]["tau_max"],
        "command_names": infos["robot"]["command_names"],
        "command_ranges": task_cfg["commands"]["ranges"],
        "observation_dim": offset,
        "observation_terms": terms,
        "normalization_folded": has_norm,
        "normalizer_mean": norm.mean.tolist() if has_norm else None,
        "normalizer_std": (norm.std + norm.eps).tolist() if has_norm else None,
        "outputs": {"actions": "a_t", "joint_targets": "q_default + action_scale * clip(a_t), rad"},
    }


def exported_policy(actor, meta: dict) -> ExportedPolicy:
    return ExportedPolicy(
        actor, meta["default_joint_pos"], meta["action_scale"], meta["action_clip"]
    ).eval()


def export_onnx(policy: ExportedPolicy, meta: dict, path: str | Path) -> Path:
    """One self-contained .onnx file with a dynamic batch dimension and the metadata."""
    import onnx

    path = Path(path)
    dummy = torch.zeros(2, meta["observation_dim"])
    with _quiet_exporter(), atomic_path(path) as tmp:
        torch.onnx.export(
            policy,
            (dummy,),
            str(tmp),
            dynamo=True,
            input_names=["obs"],
            output_names=["actions", "joint_targets"],
            dynamic_shapes={"obs": {0: torch.export.Dim("batch")}},
            external_data=False,  # one file (the weights are a few MB)
            opset_version=18,
            verbose=False,
        )
        model = onnx.load(str(tmp))
        for key, value in metadata_props(meta).items():
            model.metadata_props.append(onnx.StringStringEntryProto(key=key, value=value))
        onnx.save(model, str(tmp))
    return path


@contextlib.contextmanager
def _quiet_exporter():
    """torch.onnx's exporter logs unrelated notes (torchvision ops, deprecations) on every call."""
    log = logging.getLogger("torch.onnx")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            warnings.simplefilter("ignore", DeprecationWarning)
            yield
    finally:
        log.setLevel(level)


def metadata_props(meta: dict) -> dict[str, str]:
    """ONNX metadata: every entry as JSON text under its own key, plus the whole as one."""
    props = {k: json.dumps(v) for k, v in meta.items()}
    props[METADATA_FILE] = json.dumps(meta)
    return props


def export_torchscript(policy: ExportedPolicy, meta: dict, path: str | Path) -> Path:
    path = Path(path)
    with warnings.catch_warnings():  # TorchScript is deprecated upstream; libtorch still loads it
        warnings.simplefilter("ignore", DeprecationWarning)
        scripted = torch.jit.script(policy)
        with atomic_path(path, runtime_errors=True) as tmp:
            torch.jit.save(scripted, str(tmp), _extra_files={METADATA_FILE: json.dumps(meta)})
    return path


def export_policy(actor, infos: dict, out_dir: str | Path) -> dict[str, Path]:
    """policy.onnx, policy.pt (TorchScript) and policy.json in ``out_dir``."""
    out_dir = make_dir(out_dir)
    meta = policy_metadata(infos, actor)
    policy = exported_policy(actor, meta)
    write_text(out_dir / "policy.json", json.dumps(meta, indent=1))
    return {
        "onnx": export_onnx(policy, meta, out_dir / "policy.onnx"),
        "torchscript": export_torchscript(policy, meta, out_dir / "policy.pt"),
        "metadata": out_dir / "policy.json",
    }


def read_onnx_metadata(path: str | Path) -> dict:
    import onnx

    model = onnx.load(str(path), load_external_data=False)
    props = {p.key: p.value for p in model.metadata_props}
    return json.loads(props[METADATA_FILE])


def read_torchscript(path: str | Path):
    """(scripted module, metadata)."""
    files = {METADATA_FILE: ""}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        module = torch.jit.load(str(path), _extra_files=files)
    return module, json.loads(files[METADATA_FILE])
