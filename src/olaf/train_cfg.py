"""Training configuration: PPO, the actor and critic networks, the runner, and the run itself.

Defaults are the paper's and BDX's PPO settings (Olaf paper "Training": PPO, asymmetric
actor-critic, three layers of 512 units; BDX Table IV: 24 steps per world and iteration,
4 mini-batches, 5 epochs, clip 0.2, no entropy bonus, gamma 0.99, lambda 0.95, an adaptive
learning rate with KL target 0.01, gradient norm 1.0), the schedule moving the actor's rate
while the critic keeps 1e-4 (``ppo.critic_learning_rate``). The paper trains 100k iterations with
8192 worlds on one GPU; on a CPU the defaults shrink (``cpu_max_iterations``, the task's
``sim.num_envs_cpu``) so a laptop finishes in minutes.

On the command line the train config takes the keys below (``ppo.learning_rate=3e-4``,
``runner.max_iterations=5000``, ``actor.hidden_dims=[256,256]``, ``seed=1``, ``device=cpu``,
``run_name=no_impact``, ``resume=runs/olaf_walk/...``); every other key goes to the task.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from olaf.config import require, require_at_least, require_finite, require_positive, to_dict

# rsl_rl.utils.resolve_nn_activation's names
ACTIVATIONS = (
    "elu",
    "selu",
    "relu",
    "crelu",
    "lrelu",
    "tanh",
    "sigmoid",
    "softplus",
    "gelu",
    "swish",
    "mish",
    "identity",
)


@dataclass
class PPOCfg:
    """rsl-rl's PPO arguments (rsl_rl.algorithms.PPO)."""

    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.0  # BDX: none (rsl-rl's default would be 0.01)
    learning_rate: float = 1.0e-3  # initial; the adaptive schedule moves it
    # The critic keeps this rate while the schedule moves the actor's (olaf.rl.ppo); None: it
    # shares the actor's, as in rsl-rl (docs/training.md, "The critic's learning rate")
    critic_learning_rate: float | None = 1.0e-4
    max_grad_norm: float = 1.0
    use_clipped_value_loss: bool = True
    schedule: Literal["adaptive", "fixed"] = "adaptive"
    desired_kl: float = 0.01
    normalize_advantage_per_mini_batch: bool = False

    def __post_init__(self):
        require_at_least("num_learning_epochs", self.num_learning_epochs, 1)
        require_at_least("num_mini_batches", self.num_mini_batches, 1)
        require(0 < self.gamma <= 1, "gamma", self.gamma, "a discount in (0, 1]")
        require(0 <= self.lam <= 1, "lam", self.lam, "a GAE lambda in [0, 1]")
        for name in ("clip_param", "learning_rate", "max_grad_norm", "desired_kl"):
            require_positive(name, getattr(self, name))
        if self.critic_learning_rate is not None:
            require_positive("critic_learning_rate", self.critic_learning_rate)
        require_at_least("value_loss_coef", self.value_loss_coef, 0.0)
        require_finite("entropy_coef", self.entropy_coef)


@dataclass
class ModelCfg:
    """One MLP (rsl_rl.models.MLPModel); the actor adds a Gaussian action distribution."""

    hidden_dims: tuple[int, ...] = (512, 512, 512)
    activation: str = "elu"
    obs_normalization: bool = True  # running mean/std, folded into the exported policy
    # actor only: initial action noise in unit actions (learned, state independent); 0.3 is
    # 0.15 rad on the position targets (docs/training.md, "Falling early")
    init_std: float = 0.3

    def __post_init__(self):
        dims = self.hidden_dims
        ok = len(dims) > 0 and all(d >= 1 for d in dims)
        require(ok, "hidden_dims", dims, "one or more layer widths >= 1, e.g. [512, 512, 512]")
        require(
            self.activation in ACTIVATIONS,
            "activation",
            self.activation,
            f"one of {', '.join(ACTIVATIONS)}",
        )
        require_positive("init_std", self.init_std)


@dataclass
class RunnerCfg:
    num_steps_per_env: int = 24
    # Length of the whole run, resumes included; None: the paper's 100k on a GPU,
    # cpu_max_iterations on the CPU.
    max_iterations: int | None = None
    cpu_max_iterations: int = 40
    save_interval: int = 500  # checkpoint every this many iterations (and at the end, on Ctrl-C)
    init_at_random_ep_len: bool = True  # spread the first time-outs over the episode
    check_for_nan: bool = True

    def __post_init__(self):
        require_at_least("num_steps_per_env", self.num_steps_per_env, 1)
        require_at_least("max_iterations", self.max_iterations, 1, none="the device's default")
        require_at_least("cpu_max_iterations", self.cpu_max_iterations, 1)
        require_at_least("save_interval", self.save_interval, 1)


@dataclass
class PretrainCfg:
    """Pretraining the actor on the animation reference before PPO (``olaf.rl.pretrain``):
    DAgger rounds of regression of its mean onto the reference's PD targets. Off: the paper's
    random start."""

    enabled: bool = False
    rounds: int = 4  # the first acts with the reference, the others with the actor
    steps_per_round: int = 48  # policy steps in every world per round
    gradient_steps: int = 500  # Adam steps per round, on all the rounds' data so far
    batch_size: int = 4096
    learning_rate: float = 1.0e-3

    def __post_init__(self):
        for name in ("rounds", "steps_per_round", "gradient_steps", "batch_size"):
            require_at_least(name, getattr(self, name), 1)
        require_positive("learning_rate", self.learning_rate)


@dataclass
class TrainCfg:
    task: str = "olaf_walk"
    seed: int = 42  # rank r of a multi-GPU run uses seed + r (also for its worlds: sim.seed)
    device: str = "auto"  # auto: cuda if present, else cpu; multi-GPU: cuda:<local rank>
    run_name: str = ""  # appended to the run directory's timestamp
    log_root: str = "runs"  # runs/<task>/<timestamp>_<run_name>/
    resume: str = ""  # a run directory (its newest checkpoint) or a checkpoint file
    ppo: PPOCfg = field(default_factory=PPOCfg)
    actor: ModelCfg = field(default_factory=ModelCfg)
    critic: ModelCfg = field(default_factory=ModelCfg)
    runner: RunnerCfg = field(default_factory=RunnerCfg)
    pretrain: PretrainCfg = field(default_factory=PretrainCfg)


GPU_MAX_ITERATIONS = 100_000  # paper: 100k iterations, about two days on one RTX 4090


def max_iterations(cfg: TrainCfg, device: str) -> int:
    if cfg.runner.max_iterations is not None:
        return cfg.runner.max_iterations
    return cfg.runner.cpu_max_iterations if device == "cpu" else GPU_MAX_ITERATIONS


def rsl_rl_dict(cfg: TrainCfg) -> dict:
    """The train_cfg dict that rsl_rl.runners.OnPolicyRunner reads (rsl-rl 6.x keys)."""

    def model(m: ModelCfg, actor: bool) -> dict:
        out = {
            "class_name": "MLPModel",
            "hidden_dims": list(m.hidden_dims),
            "activation": m.activation,
            "obs_normalization": m.obs_normalization,
        }
        if actor:
            out["distribution_cfg"] = {
                "class_name": "GaussianDistribution",
                "init_std": m.init_std,
                "std_type": "scalar",
            }
        return out

    return {
        "algorithm": {"class_name": "olaf.rl.ppo:OlafPPO", **to_dict(cfg.ppo)},
        "actor": model(cfg.actor, True),
        "critic": model(cfg.critic, False),
        # The asymmetric actor-critic: the actor sees the noisy policy group, the critic the
        # privileged one.
        "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
        "num_steps_per_env": cfg.runner.num_steps_per_env,
        "save_interval": cfg.runner.save_interval,
        "check_for_nan": cfg.runner.check_for_nan,
        "logger": "tensorboard",
        "run_name": cfg.run_name,
    }
