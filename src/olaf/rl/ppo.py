"""rsl-rl's PPO, with a critic learning rate of its own (``ppo.critic_learning_rate``).

rsl-rl steps actor and critic with one Adam, and its adaptive schedule sets that Adam's learning
rate from the actor's KL divergence alone. With this task's small action noise (0.3 at the
start, falling as it learns) the KL of even Adam's smallest steps can stay above the 0.02 where
the schedule divides, so the rate sits at the schedule's floor, 1e-5 (on the CPU from the first
iteration on), and the critic would learn at that rate too. Here the critic keeps its own rate
while the schedule moves the actor's: measured in docs/training.md, "The critic's learning
rate". ``critic_learning_rate=None`` is rsl-rl's PPO unchanged.
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import PPO


class SplitRateAdam(torch.optim.Adam):
    """Adam over [actor, critic] parameter groups whose critic group keeps a fixed rate.

    rsl-rl writes the scheduled rate into every group before each step; ``step`` puts the
    critic's back.
    """

    def __init__(self, actor_params, critic_params, lr: float, critic_lr: float):
        groups = [{"params": list(actor_params), "lr": lr}]
        super().__init__(groups + [{"params": list(critic_params), "lr": critic_lr}])
        self.critic_lr = critic_lr

    def step(self, closure=None):
        self.param_groups[1]["lr"] = self.critic_lr
        return super().step(closure)


def regroup_optimizer_state(state: dict, n_actor: int | None) -> dict:
    """An Adam state as one group (``n_actor`` None) or as [actor, critic] groups split after
    the first ``n_actor`` parameters; rsl-rl orders the actor's first. Moments are kept."""
    ids = [i for g in state["param_groups"] for i in g["params"]]
    first = state["param_groups"][0]
    if n_actor is None:
        groups = [{**first, "params": ids}]
    else:
        groups = [{**first, "params": ids[:n_actor]}, {**first, "params": ids[n_actor:]}]
    return {"state": state["state"], "param_groups": groups}


class OlafPPO(PPO):
    """``ppo.critic_learning_rate``: None is rsl-rl's PPO; a number gives the critic that rate."""

    def __init__(self, *args, critic_learning_rate: float | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.critic_learning_rate = critic_learning_rate
        if critic_learning_rate is None:
            return
        actor = list(self.actor.parameters())
        seen = set(map(id, actor))
        critic = [p for p in self.critic.parameters() if id(p) not in seen]
        self.optimizer = SplitRateAdam(actor, critic, self.learning_rate, critic_learning_rate)

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        # A run resumes with the other choice than it was saved with: Adam's moments carry over.
        state = loaded_dict.get("optimizer_state_dict")
        groups = self.optimizer.param_groups
        if state is not None and len(state["param_groups"]) != len(groups):
            n_actor = len(groups[0]["params"]) if len(groups) == 2 else None
            state = regroup_optimizer_state(state, n_actor)
            loaded_dict = {**loaded_dict, "optimizer_state_dict": state}
        return super().load(loaded_dict, load_cfg, strict)
