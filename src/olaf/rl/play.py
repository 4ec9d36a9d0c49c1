"""``python play.py <checkpoint or run dir> [key=value ...] [options]``: watch a policy.

Runs the trained actor (deterministic: the Gaussian's mean) in a few worlds of the task it was
trained on, with the control input g_t either swept over its range (one dimension after the
other: nominal -> high -> low -> nominal) or drawn at random as in training; logs the robot,
its reference ghost and time series to rerun; exports the policy (ONNX + TorchScript) next to
the checkpoint. ``key=value`` arguments override the task config stored in the checkpoint.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")  # rsl-rl imports GitPython

import numpy as np
import torch

from olaf.config import (
    ArgumentParser,
    ConfigError,
    count,
    parse_cli,
    positive,
)
from olaf.env import OlafEnv
from olaf.eval.common import eval_task
from olaf.files import WriteError, as_write_error, make_dir
from olaf.managers.command import sweep_command
from olaf.reference.library import GeneratorError
from olaf.rl.checkpoint import (
    CheckpointError,
    check_compatible,
    is_shipped,
    load_checkpoint,
    obs_layout,
    run_dir_of,
    task_config,
)
from olaf.rl.export import export_policy, load_actor, read_torchscript
from olaf.rl.runner import resolve_device
from olaf.runtime.__main__ import main as runtime_main
from olaf.tasks import for_device
from olaf.viz import GHOST_RGBA, ReferenceKinematics, RerunLog, recording_path


def parse_args(argv: list[str]):
    positional, overrides = parse_cli(argv)
    p = ArgumentParser(prog="play.py", description=__doc__.splitlines()[0])
    p.add_argument(
        "checkpoint",
        nargs="?",
        default="olaf_walk",
        help="model_<n>.pt, a run directory (its newest checkpoint), or a task name for the "
        "policy shipped in policies/ (default: olaf_walk)",
    )
    p.add_argument("--worlds", type=count, default=4, help="worlds to simulate (default 4)")
    p.add_argument(
        "--seconds",
        type=positive,
        default=None,
        help="duration (default: one full sweep, or 20 s)",
    )
    p.add_argument(
        "--commands", choices=("sweep", "random"), default="sweep", help="control input g_t"
    )
    p.add_argument(
        "--sweep-seconds",
        type=positive,
        default=4.0,
        help="seconds per swept dimension",
    )
    p.add_argument(
        "--out",
        default=None,
        help="rerun file (default <run dir>/play_<checkpoint>.rrd, numbered rather than "
        "overwritten)",
    )
    p.add_argument(
        "--spawn",
        action="store_true",
        help="open the rerun viewer too (the recording is written to the file as well)",
    )
    p.add_argument("--no-rerun", action="store_true", help="no rerun logging")
    p.add_argument("--no-export", action="store_true", help="do not export ONNX / TorchScript")
    p.add_argument("--export-only", action="store_true", help="export, then stop (no simulation)")
    p.add_argument(
        "--runtime",
        action="store_true",
        help="export, then run the policy in the C MuJoCo runtime loop; the options after it go "
        "to python -m olaf.runtime (e.g. --show demo --rerun show.rrd)",
    )
    p.add_argument(
        "--device", default="cpu", help="simulation device (default cpu; 'auto' for the GPU)"
    )
    p.add_argument(
        "--disturb",
        action="store_true",
        help="the training's randomization, pushes, costume forces and hot neck starts; "
        "default: the evaluation setting (olaf.eval), nominal robot, undisturbed, neck at 45 C",
    )
    return p.parse_args(positional), overrides


def main(argv: list[str]) -> int:
    args, overrides = parse_args(argv)
    ckpt, data = load_checkpoint(args.checkpoint)
    cfg = task_config(data, overrides)
    run_dir = run_dir_of(ckpt)
    if is_shipped(data):
        # its exports are shipped beside it, and nothing is written into the repository
        run_dir = make_dir(Path("runs") / "play")
        args.no_export = args.no_export or not args.export_only

    device = resolve_device(args.device)
    cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, device=device))
    cfg = for_device(cfg, device)  # --disturb does not pass through eval_task
    if not args.disturb:
        # episodes outlast any play, as in the evaluation (a fall still restarts the world)
        cfg = eval_task(cfg, seconds=args.seconds or 600.0, device=device, seed=cfg.sim.seed)

    from tensordict import TensorDict

    env = OlafEnv(cfg, num_envs=args.worlds, device=device)
    check_compatible(ckpt, data, cfg.name, obs_layout(env), env.num_actions)
    obs_td = lambda obs: TensorDict(dict(obs), batch_size=[env.num_envs], device=env.device)  # noqa: E731
    actor = load_actor(data, obs_td(env.obs), env.num_actions).to(env.device)
    print(
        f"[{cfg.name}] {ckpt} (after {int(data['iter']) + 1} iterations), "
        f"{env.num_envs} worlds on {device}"
    )

    if not args.no_export or args.export_only:
        export_and_check(actor.cpu(), data["infos"], run_dir / "exported", env.obs["policy"].cpu())
        actor.to(env.device)
    if args.export_only:
        return 0

    low, high = env.commands.low, env.commands.high
    n_dims = len(env.commands.names)
    seconds = args.seconds
    if seconds is None:
        seconds = n_dims * args.sweep_seconds if args.commands == "sweep" else 20.0
    steps = max(1, int(round(seconds / env.dt)))

    log = None
    if not args.no_rerun:
        out = recording_path(args.out, run_dir / f"play_{ckpt.stem}.rrd")
        log = PlayLog(env, out, spawn=args.spawn)

    stats = PlayStats(env.num_envs, env.device)
    t0 = time.time()
    interrupted = False
    try:
        with torch.inference_mode():
            obs = env.obs
            for step in range(steps):
                t = step * env.dt
                if args.commands == "sweep":
                    g = sweep_command(low, high, t, args.sweep_seconds)
                    obs = env.set_command(
                        torch.arange(env.num_envs, device=env.device), g.expand(env.num_envs, -1)
                    )
                actions = actor(obs_td(obs))
                obs, reward, terminated, truncated, _ = env.step(actions)
                stats.add(env, reward, terminated)
                if log is not None:
                    log.step(step + 1, (step + 1) * env.dt, env, reward)
    except KeyboardInterrupt:  # keep what ran: the recording and the summary so far
        interrupted = True
    wall = time.time() - t0
    if log is not None:
        log.close()
        if log.viz.viewer_problem:
            print(f"[{cfg.name}] note: {log.viz.viewer_problem}", file=sys.stderr)
        print(f"[{cfg.name}] rerun recording {log.path} (view: rerun {log.path})")
    done = stats.steps * env.dt
    how = f"interrupted after {done:.1f} of {seconds:.1f} s" if interrupted else f"{done:.1f} s"
    print(f"[{cfg.name}] {how} simulated in {wall:.1f} s: {stats.summary()}")
    return 130 if interrupted else 0


class PlayStats:
    """Mean tracking error, hottest neck actuator, falls, mean reward per step."""

    def __init__(self, n: int, device):
        self.track_sum = torch.zeros((), device=device)
        self.reward_sum = torch.zeros((), device=device)
        self.falls = torch.zeros((), dtype=torch.long, device=device)
        self.neck_max = torch.full((), -math.inf, device=device)
        self.steps = 0

    def add(self, env, reward, terminated) -> None:
        neck = env.state.temperature[:, env.index.neck]
        self.track_sum += env.tracking_error().mean()
        self.reward_sum += reward.mean()
        self.falls += terminated.sum()
        self.neck_max = torch.maximum(self.neck_max, neck.max())
        self.steps += 1

    def summary(self) -> str:
        n = max(self.steps, 1)
        return (
            f"tracking error {math.degrees(float(self.track_sum) / n):.2f} deg, "
            f"neck max {float(self.neck_max):.1f} C, falls {int(self.falls)}, "
            f"reward/step {float(self.reward_sum) / n:.3f}"
        )


class PlayLog:
    """What play sends to rerun (see olaf.viz for the entity paths), a block of steps at a time."""

    SPACING_M = 1.5  # worlds overlap in the simulator; draw them side by side
    BLOCK_STEPS = 250  # 5 s per block: the viewer (--spawn) follows closely, files stay small

    def __init__(self, env, path, spawn: bool):
        self.path = path
        self.viz = RerunLog(env.robot.model, path=path, spawn=spawn)
        self.kin = ReferenceKinematics(env.robot.model)
        joints = env.robot.groups["backbone"]
        for i in range(env.num_envs):
            root = f"world/env_{i}"
            self.viz.set_offset(root, [0.0, self.SPACING_M * i, 0.0])
            self.viz.log_robot_model(f"{root}/robot")
            self.viz.log_robot_model(f"{root}/reference", rgba=GHOST_RGBA)
            self.viz.series_names(f"env_{i}/temperature", joints)
            self.viz.series_names(f"env_{i}/foot_vz", ["left", "right"])
            self.viz.series_names(f"env_{i}/tracking_error/joints", joints)
            self.viz.series_names(f"env_{i}/command", env.commands.names)
            self.viz.series_names(f"env_{i}/reward/terms", env.rewards.names)
        self.n, self.T_max = env.num_envs, env.cfg.thermal.T_max
        self.rows: list[dict] = []

    def step(self, step: int, t: float, env, reward) -> None:
        """Record one step (host copies of a few worlds); send when a block is full."""
        views = env.sim.views
        ref_qpos, _ = env.reference_to_state(env.ref, env.path_frame)
        gx, gq = self.kin(ref_qpos.cpu().numpy().astype(np.float64))
        host = lambda t: t.detach().cpu().numpy().copy()  # noqa: E731  (a copy: views change)
        self.rows.append(
            {
                "step": step,
                "t": t,
                "xpos": host(views.xpos),
                "xquat": host(views.xquat),
                "ref_xpos": gx,
                "ref_xquat": gq,
                "temperature": host(env.state.temperature),
                "foot_vz": host(env.sim.accum.foot_vz),
                "err": np.degrees(host((env.state.q - env.ref.joint_pos).abs())),
                "command": host(env.commands.command),
                "reward": host(reward),
                "terms": host(env.rewards.last_terms),
            }
        )
        if len(self.rows) >= self.BLOCK_STEPS:
            self.flush()

    def flush(self) -> None:
        if not self.rows:
            return
        col = {k: np.stack([r[k] for r in self.rows]) for k in self.rows[0]}  # (T, ...) each
        self.rows = []
        bodies, scalars = {}, {}
        for i in range(self.n):
            bodies[f"world/env_{i}/robot"] = (col["xpos"][:, i], col["xquat"][:, i])
            bodies[f"world/env_{i}/reference"] = (col["ref_xpos"][:, i], col["ref_xquat"][:, i])
            e = f"env_{i}"
            scalars[f"{e}/temperature"] = col["temperature"][:, i]
            scalars[f"{e}/temperature/T_max"] = np.full(len(col["t"]), self.T_max)
            scalars[f"{e}/foot_vz"] = col["foot_vz"][:, i]
            scalars[f"{e}/tracking_error/joints"] = col["err"][:, i]
            scalars[f"{e}/tracking_error/mean"] = col["err"][:, i].mean(axis=1)
            scalars[f"{e}/command"] = col["command"][:, i]
            scalars[f"{e}/reward/total"] = col["reward"][:, i]
            scalars[f"{e}/reward/terms"] = col["terms"][:, i]
        self.viz.send(col["step"], col["t"], bodies, scalars)

    def close(self) -> None:
        self.flush()
        self.viz.close()


def export_and_check(actor, infos: dict, out_dir: Path, obs: torch.Tensor) -> None:
    """Export, then run both files on ``obs`` and compare with the torch actor."""
    files = export_policy(actor, infos, out_dir)
    with torch.no_grad():
        expected = _actor_mean(actor, obs)
        scripted, _ = read_torchscript(files["torchscript"])
        ts_err = float((scripted(obs)[0] - expected).abs().max())
    msg = f"exported {files['onnx']} and {files['torchscript'].name}"
    msg += f" (TorchScript max |diff| {ts_err:.1e}"
    try:
        import onnxruntime as ort

        sess = ort.InferenceSession(str(files["onnx"]), providers=["CPUExecutionProvider"])
        onnx_out = sess.run(["actions"], {"obs": obs.numpy()})[0]
        msg += f", ONNX {float(np.abs(onnx_out - expected.numpy()).max()):.1e})"
    except ImportError:
        msg += "; onnxruntime not installed, ONNX not checked)"
    print(msg)


def _actor_mean(actor, obs: torch.Tensor) -> torch.Tensor:
    """The torch actor's deterministic action for a raw policy observation batch."""
    from tensordict import TensorDict

    return actor(TensorDict({"policy": obs}, batch_size=[obs.shape[0]]))


def run_in_runtime(argv: list[str]) -> int:
    """``play.py <checkpoint> --runtime [runtime options]``: export the policy, then run it in the
    deployment loop (C MuJoCo, one world, the animation engine; ``python -m olaf.runtime``)."""
    i = argv.index("--runtime")
    ours, runtime_args = argv[:i], argv[i + 1 :]

    ckpt, data = load_checkpoint(parse_args(ours)[0].checkpoint)
    if is_shipped(data):  # its ONNX export lies beside it
        return runtime_main([str(ckpt.with_suffix(".onnx")), *runtime_args])
    code = main([*ours, "--export-only"])
    if code:
        return code
    return runtime_main([str(run_dir_of(ckpt) / "exported"), *runtime_args])


def cli(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        if "--runtime" in argv:
            return run_in_runtime(argv)
        return main(argv)
    except (ConfigError, CheckpointError, GeneratorError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (WriteError, OSError) as e:  # a full disk or a read-only folder
        if (fault := as_write_error(e)) is None:
            raise
        print(f"error: {fault}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # before the rollout began (within it, main keeps what ran)
        print("aborted", file=sys.stderr)
        return 130
