"""Gymnasium registration: ``gymnasium.make("Olaf-Walk-v0")`` (one world, a ``gymnasium.Env``) and
``gymnasium.make_vec("Olaf-Walk-v0", num_envs=64)`` (a ``gymnasium.vector.VectorEnv`` over that
many OlafEnv worlds). Both speak numpy, so gymnasium's wrappers work;
``make_vec(..., torch_output=True)`` keeps the tensors on the simulator's device instead.

Observations are the policy group; the privileged critic group is ``info["critic"]``. The
vector env resets a world in the step it ends (gymnasium's same-step autoreset, as Isaac Lab
does): that step returns the new episode's first observation, with the one it ended on in
``info["final_obs"]`` (and that step's info in ``info["final_info"]``, masks ``_final_obs`` and
``_final_info``); ``info["time_outs"]`` separates truncations from failures. The single-world env
returns the observation it ended on and starts again at ``reset()``.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from olaf.env import make_env

TASK_IDS = {"Olaf-Stand-v0": "olaf_stand", "Olaf-Walk-v0": "olaf_walk"}


class OlafVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        task: str,
        num_envs: int | None = None,
        device: str | None = None,
        overrides=(),
        torch_output: bool = False,
    ):

        self.env = make_env(task, overrides, num_envs=num_envs, device=device, keep_final_obs=True)
        self.num_envs = self.env.num_envs
        self.torch_output = torch_output
        dim = self.env.observation_dims()["policy"]
        clip = float(self.env.cfg.actions.clip)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (dim,), np.float32)
        self.single_action_space = spaces.Box(-clip, clip, (self.env.num_actions,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.num_envs, dim), np.float32)
        self.action_space = spaces.Box(
            -clip, clip, (self.num_envs, self.env.num_actions), np.float32
        )

    def _out(self, x: torch.Tensor):
        return x if self.torch_output else x.detach().cpu().numpy()

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed, options=options)
        if seed is not None:  # the worlds draw from torch's generator
            torch.manual_seed(seed)
        obs = self.env.restart()
        return self._out(obs["policy"]), {"critic": self._out(obs["critic"])}

    def step(self, actions):
        a = torch.as_tensor(actions, dtype=torch.float32, device=self.env.device)
        obs, reward, terminated, truncated, extras = self.env.step(a)
        info = {
            "critic": self._out(obs["critic"]),
            "time_outs": self._out(truncated),
            "log": {k: float(v) for k, v in extras["log"].items()},
        }
        ended = (terminated | truncated).nonzero().squeeze(-1).tolist()
        if ended:
            final = extras["final_obs"]
            for i in ended:
                last = {
                    "final_obs": self._out(final["policy"][i]),
                    "final_info": {"critic": self._out(final["critic"][i])},
                }
                info = self._add_info(info, last, i)
        return (
            self._out(obs["policy"]),
            self._out(reward),
            self._out(terminated),
            self._out(truncated),
            info,
        )


class OlafGymEnv(gymnasium.Env):
    """One Olaf world as a ``gymnasium.Env`` (numpy in and out)."""

    metadata = {"render_modes": []}

    def __init__(self, task: str, device: str | None = None, overrides=()):
        self.vec = OlafVectorEnv(task, num_envs=1, device=device, overrides=overrides)
        self.observation_space = self.vec.single_observation_space
        self.action_space = self.vec.single_action_space

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs, info = self.vec.reset(seed=seed, options=options)
        return obs[0], {"critic": info["critic"][0]}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.vec.step(np.asarray(action)[None])
        if terminated[0] or truncated[0]:  # the world has already restarted: show its end
            return (
                info["final_obs"][0],
                float(reward[0]),
                bool(terminated[0]),
                bool(truncated[0]),
                {"critic": info["final_info"]["critic"][0]},
            )
        return obs[0], float(reward[0]), False, False, {"critic": info["critic"][0]}


def register_tasks() -> None:
    for gym_id, task in TASK_IDS.items():
        if gym_id not in gymnasium.registry:
            gymnasium.register(
                id=gym_id,
                entry_point=f"{__name__}:OlafGymEnv",
                vector_entry_point=f"{__name__}:OlafVectorEnv",
                kwargs={"task": task},
            )


register_tasks()
