"""Where an episode starts: a command, a phase and a path frame drawn, the robot placed exactly
on its reference, then perturbed.

Both take ``env``, an OlafEnv or the runtime's view of one C MuJoCo world, which holds the same
index tensors (backbone qpos and dof ids, joint limits, the stand keyframe, the terrain).
"""

from __future__ import annotations

import dataclasses

import torch

from olaf import worlds as W
from olaf.reference import path_frame as pf
from olaf.rotations import quat_apply_inverse


def perturb_start(env, qpos, qvel):
    """Start around the reference, not exactly on it (``reset`` in the task config)."""
    c, n = env.cfg.reset, qpos.shape[0]

    def noise(k, amplitude):
        return W.uniform((n, k), (-amplitude, amplitude), env.device)

    qpos = qpos.clone()
    qvel = qvel.clone()
    qpos[:, env.backbone_qpos] += noise(env.num_actions, c.joint_pos_noise)
    qvel[:, env.backbone_dof_ids] += noise(env.num_actions, c.joint_vel_noise)
    qvel[:, 0:6] += noise(6, c.root_vel_noise)
    lo, hi = env.joint_limits[:, 0], env.joint_limits[:, 1]
    qpos[:, env.backbone_qpos] = torch.maximum(torch.minimum(qpos[:, env.backbone_qpos], hi), lo)
    return qpos, qvel


def state_on_reference(env, ref, frame) -> tuple[torch.Tensor, torch.Tensor]:
    """MuJoCo qpos, qvel of the robot exactly on the reference (show joints at default)."""
    n = frame.shape[0]
    qpos = env.stand_qpos.repeat(n, 1)
    qvel = torch.zeros(n, env.robot.model.nv, device=env.device)
    quat_w = pf.quat_to_world(frame, ref.torso_quat)
    qpos[:, 0:3] = pf.pos_to_world(frame, ref.torso_pos)
    qpos[:, 0:3] += torch.stack(
        (torch.zeros(n, device=env.device),) * 2 + (env.terrain.height_at(qpos[:, :2]),), 1
    )
    qpos[:, 3:7] = quat_w
    qpos[:, env.backbone_qpos] = ref.joint_pos
    qvel[:, 0:3] = pf.vec_to_world(frame, ref.torso_lin_vel)
    qvel[:, 3:6] = quat_apply_inverse(quat_w, pf.vec_to_world(frame, ref.torso_ang_vel))
    qvel[:, env.backbone_dof_ids] = ref.joint_vel
    return qpos, qvel


def draw_starts(env, n: int) -> dict:
    """n next-episode draws: command and its hold, phase, path frame, reference, start."""
    dev = env.device
    command, hold = env.commands.draw(n)
    phase = env.task_kind.start_phase(n, dev)
    yaw = W.uniform(n, (-torch.pi, torch.pi), dev)
    frame = torch.stack((torch.zeros_like(yaw),) * 2 + (yaw,), 1)
    ref = env.reference(frame, command, phase)
    qpos, qvel = perturb_start(env, *state_on_reference(env, ref, frame))
    return dict(command=command, hold=hold, phase=phase, frame=frame, ref=ref, qpos=qpos,
                qvel=qvel)  # fmt: skip


def refill_start_pool(pool: dict, new: dict) -> None:
    """``new`` draws copied into the pool's tensors in place (a recorded step reads them where
    they are)."""
    with torch.no_grad():
        for key, value in new.items():
            if key == "ref":
                for f in dataclasses.fields(value):
                    getattr(pool["ref"], f.name).copy_(getattr(value, f.name))
            else:
                pool[key].copy_(value)
