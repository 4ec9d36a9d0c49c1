"""Gymnasium registration: ``gymnasium.make_vec("Olaf-Walk-v0", num_envs=64)``.

The tasks are batched by nature, so they register a vector entry point: a
``gymnasium.vector.VectorEnv`` over the OlafEnv worlds. Observations are the policy group
(a torch tensor on the simulator's device, shape (num_envs, dim)); the privileged critic group is
in ``info["critic"]``. Worlds reset themselves when they end (autoreset in the same step, as
Isaac Lab does); ``info["time_outs"]`` separates truncations from failures.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector import VectorEnv

TASK_IDS = {"Olaf-Stand-v0": "olaf_stand", "Olaf-Walk-v0": "olaf_walk"}


class OlafVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP}

    def __init__(
        self, task: str, num_envs: int | None = None, device: str | None = None, overrides=()
    ):
        from olaf.env import make_env

        self.env = make_env(task, overrides, num_envs=num_envs, device=device)
        self.num_envs = self.env.num_envs
        dim = self.env.observation_dims()["policy"]
        clip = float(self.env.cfg.actions.clip)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (dim,), np.float32)
        self.single_action_space = spaces.Box(-clip, clip, (self.env.num_actions,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.num_envs, dim), np.float32)
        self.action_space = spaces.Box(
            -clip, clip, (self.num_envs, self.env.num_actions), np.float32
        )

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            torch.manual_seed(seed)
        obs = self.env.restart()
        return obs["policy"], {"critic": obs["critic"]}

    def step(self, actions):
        a = torch.as_tensor(actions, dtype=torch.float32, device=self.env.device)
        obs, reward, terminated, truncated, extras = self.env.step(a)
        info = {"critic": obs["critic"], "time_outs": truncated, "log": extras["log"]}
        return obs["policy"], reward, terminated, truncated, info


def register_tasks() -> None:
    for gym_id, task in TASK_IDS.items():
        if gym_id not in gymnasium.registry:
            gymnasium.register(
                id=gym_id,
                vector_entry_point=f"{__name__}:OlafVectorEnv",
                kwargs={"task": task},
            )


register_tasks()
