"""Which physics backend a task runs on (``sim.backend``), and building it from the task config."""

from __future__ import annotations

from olaf.sim.mujoco_sim import MujocoSimulator
from olaf.sim.simulator import Simulator

BACKENDS = ("warp", "mujoco")


def resolve_backend(backend: str, device: str) -> str:
    """auto: MuJoCo-Warp on CUDA, C MuJoCo on the CPU. C MuJoCo runs on the CPU only."""
    if backend == "auto":
        return "warp" if str(device).startswith("cuda") else "mujoco"
    if backend not in BACKENDS:
        raise ValueError(f"sim.backend={backend!r}: expected one of auto, {', '.join(BACKENDS)}")
    if backend == "mujoco" and str(device).startswith("cuda"):
        raise ValueError(
            f"sim.backend=mujoco runs on the CPU: with device {device}, use sim.backend=warp "
            "(or auto), or sim.device=cpu"
        )
    return backend


def make_simulator(sim_cfg, robot, num_worlds: int, device: str, check_every: int = 50):
    """The task's simulator: ``Simulator`` (MuJoCo-Warp) or ``MujocoSimulator`` (C MuJoCo)."""
    common = dict(
        decimation=sim_cfg.decimation,
        check_every=check_every,
        solver_iterations=sim_cfg.solver_iterations,
        solver_ls_iterations=sim_cfg.solver_ls_iterations,
    )
    if resolve_backend(sim_cfg.backend, device) == "mujoco":
        return MujocoSimulator(robot, num_worlds, threads=sim_cfg.threads, **common)
    return Simulator(
        robot, num_worlds, device=device, nconmax=sim_cfg.nconmax, njmax=sim_cfg.njmax, **common
    )
