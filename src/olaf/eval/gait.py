"""A walking policy at a fixed command, recorded for gait-phase profiles (impact, heel-toe)."""

from __future__ import annotations

import numpy as np

from olaf.config import count, finite, positive
from olaf.eval import metrics
from olaf.eval.common import Policy, Recorder, command_vector, rollout
from olaf.rotations import quat_mul
from olaf.terms.rewards import IMPACT_A_MAX, ImpactReduction


def walk_run(policy: Policy, args, seconds: float, reference_poses: bool = False) -> dict:
    """Walk at g = (neck 0, vx, vy, yaw rate) from ``args`` for ``seconds``; per step: gait
    phase, sole heights and vertical velocities (measured and reference), contacts, the impact
    accumulators, sole pitch, the joint errors; optionally the reference poses (qpos)."""
    if policy.kind != "walk":
        raise ValueError(f"{policy.path} is a {policy.kind} policy; this experiment walks")
    env = policy.make_env(args.worlds, args.device, seconds=seconds, seed=args.seed)
    g = command_vector(env, vx=args.vx, vy=args.vy, yaw_rate=args.yaw_rate)
    # Saturate as the impact reward does, by building it, also where its weight is 0 (the
    # reward manager then never built it), so both arms of the impact experiment report what
    # the reward sees on the same scale.
    term = policy.cfg.rewards.get("impact_reduction")
    impact = {"a_max": IMPACT_A_MAX, **(term.params if term is not None else {})}
    ImpactReduction(env, **impact)
    rec = Recorder()
    site_quat = env.foot_site_quat

    def record(env, terminated, truncated):
        s, v, acc = env.state, env.sim.views, env.sim.accum
        quat = quat_mul(v.xquat[:, env.foot_bodies], site_quat.expand(env.num_envs, -1, -1))
        row = dict(
            phase=env.phase,
            valid=~(terminated | truncated),
            fell=terminated,
            err=(s.q - env.ref.joint_pos).abs(),
            foot_z=s.foot_height,
            foot_vz=acc.foot_vz,
            foot_dvz_sq=acc.foot_dvz_sq,
            foot_dvz_sq_clipped=acc.foot_dvz_sq_clipped,
            contact=s.foot_contact,
            ref_foot_z=env.ref.foot_pos_w[..., 2]
            - env.terrain.height_at(env.ref.foot_pos_w[..., :2]),
            ref_contact=env.ref.contact,
            pitch=metrics.sole_pitch_from_quat(quat),
        )
        if reference_poses:
            row["ref_qpos"] = env.reference_to_state(env.ref, env.path_frame)[0]
        rec.add(**row)

    done, wall = rollout(
        env, policy, int(round(seconds / env.dt)), lambda t: g, record, name=f"walk {policy.label}"
    )
    a: dict = rec.arrays()  # the arrays, and "_info" below
    a["ref_foot_vz"] = metrics.central_difference(a["ref_foot_z"], env.dt)
    if reference_poses:
        a["ref_pitch"] = metrics.sole_pitch_of_qpos(
            env.robot.model, a.pop("ref_qpos").astype(np.float64), env.robot.foot_site_ids
        )
    a["_info"] = {
        "dt": env.dt,
        "substeps": env.cfg.sim.decimation,
        "period_s": float(env.reference.period),
        "a_max": float(impact["a_max"]),
        "wall_s": wall,
        "steps": done,
        "worlds": env.num_envs,
        "command": dict(zip(env.commands.names, g.tolist(), strict=True)),
    }
    return a


def profile(a: dict, key: str, foot: int, bins: int, valid_key: str = "valid"):
    """Gait-cycle mean and std of a[key][..., foot]."""
    return metrics.phase_profile(a["phase"], a[key][..., foot], a[valid_key], bins)


def add_walk_arguments(p, vx: float) -> None:
    p.add_argument("--seconds", type=positive, default=60.0, help="simulated seconds per policy")
    p.add_argument("--worlds", type=count, default=4)
    p.add_argument("--vx", type=finite, default=vx, help="forward path velocity command (m/s)")
    p.add_argument("--vy", type=finite, default=0.0)
    p.add_argument("--yaw-rate", type=finite, default=0.0)
    p.add_argument("--bins", type=count, default=36, help="gait-phase bins (36 = one per step)")
