"""Policies as the runtime sees them: a frozen file (ONNX or TorchScript) with its metadata.

``Policy.load(path)`` gives a callable obs (obs_dim,) -> action (15,) and ``.metadata``; it never
touches the training code. The files are those of ``olaf.rl.export``: the observation normalizer
is folded into the network, the metadata (``metadata.json`` inside the file: ONNX
``metadata_props``, TorchScript ``extra_files``; or a ``policy.json`` beside it) names the task,
the joints, the default pose, the action scale and clip, and the observation layout.

``ReferenceStandIn`` is NOT a learned policy: it outputs a = (q_ref - q_default) / action_scale,
i.e. PD on the animation reference. It holds Olaf up while standing and lets the runtime's
machinery (switching, show, animation) be exercised before trained policies exist; walking on
it is not balanced and does not last long.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from olaf.kinds import COMMAND_NAMES
from olaf.paths import POLICY_DIR
from olaf.tasks import load_task

METADATA_FILE = "metadata.json"  # the name olaf.rl.export stores the metadata under


def shipped_onnx() -> list[Path]:
    """policies/olaf_stand.onnx and policies/olaf_walk.onnx, those that exist."""
    return [p for p in (POLICY_DIR / f"olaf_{k}.onnx" for k in ("stand", "walk")) if p.exists()]


class PolicyError(ValueError):
    """A policy file that cannot be used (one line)."""


@dataclass
class PolicyMetadata:
    """What the runtime needs besides the weights."""

    task: str  # e.g. "olaf_walk": the task whose observation and command definitions apply
    kind: str  # "stand" | "walk"
    joint_names: tuple[str, ...]  # action order
    default_joint_pos: np.ndarray  # (15,) rad
    action_scale: np.ndarray  # (15,) rad per unit action
    action_clip: float
    command_names: tuple[str, ...]
    observation_terms: list[tuple[str, int]]  # [(term, size)] in order
    policy_dt_s: float = 0.02
    raw: dict = field(default_factory=dict)

    @property
    def observation_dim(self) -> int:
        return sum(n for _, n in self.observation_terms)

    @classmethod
    def from_dict(cls, meta: dict, source: str = "") -> PolicyMetadata:
        need = ("task", "joint_names", "default_joint_pos", "action_scale", "observation_terms")
        missing = [k for k in need if k not in meta]
        if missing:
            raise PolicyError(f"{source}: policy metadata lacks {missing}")
        terms = [
            (t["name"], int(t["size"])) if isinstance(t, dict) else (t[0], int(t[1]))
            for t in meta["observation_terms"]
        ]
        kind = meta.get("kind") or _kind_of_task(meta["task"], meta.get("command_names"))
        return cls(
            task=meta["task"],
            kind=kind,
            joint_names=tuple(meta["joint_names"]),
            default_joint_pos=np.asarray(meta["default_joint_pos"], dtype=np.float64),
            action_scale=np.asarray(meta["action_scale"], dtype=np.float64),
            action_clip=float(meta.get("action_clip", 10.0)),
            command_names=tuple(meta.get("command_names") or COMMAND_NAMES[kind]),
            observation_terms=terms,
            policy_dt_s=float(meta.get("policy_dt_s", 0.02)),
            raw=dict(meta),
        )

    def check_robot(self, robot) -> None:
        """The policy must drive this robot's backbone in its actuator order."""
        names = tuple(robot.groups["backbone"])
        if self.joint_names != names:
            raise PolicyError(
                f"policy for {self.task}: joints {self.joint_names} differ from the robot's "
                f"backbone {names}"
            )
        if self.default_joint_pos.shape != (len(names),) or self.action_scale.shape != (
            len(names),
        ):
            raise PolicyError(f"policy for {self.task}: default pose / action scale not (15,)")


def _kind_of_task(task: str, command_names) -> str:
    if command_names is not None:
        for kind, names in COMMAND_NAMES.items():
            if tuple(command_names) == names:
                return kind
    for kind in ("stand", "walk"):
        if task.endswith(kind):
            return kind
    raise PolicyError(f"cannot tell whether task {task!r} is a standing or a walking policy")


class Policy:
    """A frozen policy: ``policy(obs)`` -> a_t (15,), float64 numpy in and out."""

    metadata: PolicyMetadata
    reads_reference = False  # True: it needs ``reference`` (the joint reference) at every call

    def __call__(self, obs: np.ndarray, reference=None) -> np.ndarray:
        raise NotImplementedError

    @property
    def kind(self) -> str:
        return self.metadata.kind

    def targets(self, action: np.ndarray) -> np.ndarray:
        """PD targets q_default + action_scale * clip(a) (as in training and in the export)."""
        m = self.metadata
        return m.default_joint_pos + m.action_scale * np.clip(action, -m.action_clip, m.action_clip)

    @staticmethod
    def load(path: str | Path) -> Policy:
        """An exported policy: ``.onnx`` (onnxruntime) or TorchScript (``.pt``, ``.ts``)."""
        path = Path(path)
        if not path.exists():
            raise PolicyError(f"{path}: no such policy file")
        if path.suffix == ".onnx":
            return OnnxPolicy(path)
        if path.suffix in (".pt", ".ts", ".jit", ".torchscript"):
            return TorchScriptPolicy(path)
        raise PolicyError(f"{path}: unknown policy format (expected .onnx or TorchScript .pt)")


def _is_checkpoint(path: Path) -> bool:
    """A training or shipped checkpoint (``torch.save`` of a dict with the actor's state),
    which the runtime does not run: it runs exports, away from the training code."""
    import torch

    try:
        data = torch.load(path, map_location="cpu", weights_only=False)
    except Exception:  # not a torch file at all: the caller's error says so
        return False
    return isinstance(data, dict) and "actor_state_dict" in data


def _sidecar_metadata(path: Path) -> dict | None:
    for p in (path.with_suffix(".json"), path.parent / "policy.json"):
        if p.exists():
            try:
                return json.loads(p.read_text())
            except (json.JSONDecodeError, UnicodeDecodeError) as e:
                raise PolicyError(
                    f"{p}: not readable JSON ({e}); export the policy again"
                ) from None
    return None


def _first_output(out) -> np.ndarray:
    """The export returns (actions, joint_targets); a plain module returns the actions."""
    if isinstance(out, (tuple, list)):
        out = out[0]
    return np.asarray(out, dtype=np.float64)


class TorchScriptPolicy(Policy):
    def __init__(self, path: Path):
        import torch

        files = {METADATA_FILE: ""}
        try:
            with warnings.catch_warnings():  # torch.jit is deprecated but what the export writes
                warnings.simplefilter("ignore", DeprecationWarning)
                self.module = torch.jit.load(str(path), map_location="cpu", _extra_files=files)
        except RuntimeError as e:
            if _is_checkpoint(path):
                onnx = path.with_suffix(".onnx")
                hint = f"{onnx}, shipped beside it" if onnx.exists() else "its export"
                raise PolicyError(
                    f"{path} is a checkpoint, not an exported policy: the runtime runs {hint} "
                    f"(python play.py {path} --export-only writes one)"
                ) from None
            raise PolicyError(f"{path}: not a TorchScript file ({str(e).splitlines()[0]})") from e
        self.module.eval()
        meta = json.loads(files[METADATA_FILE]) if files[METADATA_FILE] else _sidecar_metadata(path)
        if meta is None:
            raise PolicyError(f"{path}: no {METADATA_FILE} inside the file and no policy.json")
        self.metadata = PolicyMetadata.from_dict(meta, str(path))
        self._torch = torch

    def __call__(self, obs: np.ndarray, reference=None) -> np.ndarray:
        torch = self._torch
        with torch.inference_mode():
            x = torch.as_tensor(np.asarray(obs, dtype=np.float32)).reshape(1, -1)
            out = self.module(x)
            if isinstance(out, (tuple, list)):
                out = out[0]
            return out[0].double().numpy()


class OnnxPolicy(Policy):
    def __init__(self, path: Path):
        try:
            import onnxruntime as ort
        except ImportError as e:
            raise PolicyError(
                f"{path}: ONNX policies need onnxruntime (pip install onnxruntime), or use the "
                "TorchScript export (.pt)"
            ) from e
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1  # one small MLP per tick: threads cost more than they give
        opts.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        except Exception as e:  # onnxruntime's own exception types (InvalidProtobuf, Fail, ...)
            msg = " ".join(str(e).split())[:160]
            raise PolicyError(f"{path}: not a readable ONNX file (truncated?): {msg}") from None
        props = self.session.get_modelmeta().custom_metadata_map
        meta = (
            json.loads(props[METADATA_FILE]) if METADATA_FILE in props else _sidecar_metadata(path)
        )
        if meta is None:
            raise PolicyError(f"{path}: no {METADATA_FILE} in metadata_props and no policy.json")
        self.metadata = PolicyMetadata.from_dict(meta, str(path))
        self.input_name = self.session.get_inputs()[0].name

    def __call__(self, obs: np.ndarray, reference=None) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32).reshape(1, -1)
        return _first_output(self.session.run(None, {self.input_name: x})[0])[0]


class ReferenceStandIn(Policy):
    """PD on the animation reference: a = (q_ref - q_default) / action_scale. Not a learned
    policy (see the module docstring); it reads the reference, not the observation."""

    reads_reference = True

    def __init__(self, metadata: PolicyMetadata):
        self.metadata = metadata

    @classmethod
    def for_task(cls, task: str, robot, observation_terms) -> ReferenceStandIn:
        """Metadata from the task config, as the export would write it."""
        cfg = load_task(task)
        names = tuple(robot.groups["backbone"])
        neck = set(robot.groups["neck"])
        scale = [cfg.actions.scale_neck if n in neck else cfg.actions.scale_legs for n in names]
        meta = PolicyMetadata(
            task=task,
            kind=cfg.kind,
            joint_names=names,
            default_joint_pos=robot.default_joint_pos("backbone").astype(np.float64),
            action_scale=np.asarray(scale, dtype=np.float64),
            action_clip=cfg.actions.clip,
            command_names=COMMAND_NAMES[cfg.kind],
            observation_terms=list(observation_terms),
            raw={"stand_in": "PD on the reference"},
        )
        return cls(meta)

    def __call__(self, obs: np.ndarray, reference=None) -> np.ndarray:
        if reference is None:
            raise ValueError("the reference stand-in needs the reference joint targets")
        m = self.metadata
        return (np.asarray(reference, dtype=np.float64) - m.default_joint_pos) / m.action_scale
