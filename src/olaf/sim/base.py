"""What every simulator backend does the same way on the host: world selections, targets, external
wrenches, the step count and its periodic check, and per-world field bookkeeping.

A backend (``Simulator``: MuJoCo-Warp; ``MujocoSimulator``: C MuJoCo) provides ``views`` (with
``q_target``, ``xfrc_applied``, ``diverged``, ``diverged_step``), ``advance``, ``check``,
``_field_view`` and ``_field_defaults``; the environment sees only this interface.
"""

from __future__ import annotations

import numpy as np
import torch

from olaf import worlds as W
from olaf.actuators import PARAM_NAMES
from olaf.sim.views import NativeViews, SimViews


def set_solver_limits(model, iterations: int | None, ls_iterations: int | None) -> None:
    """The constraint solver's iteration limits on a model (None: keep the MJCF's)."""
    for name, value in (("iterations", iterations), ("ls_iterations", ls_iterations)):
        if value is not None:
            if int(value) < 1:
                raise ValueError(f"solver {name}={value}: expected at least 1")
            setattr(model.opt, name, int(value))


class SimulatorBase:
    num_worlds: int
    torch_device: torch.device
    randomized_fields: tuple[str, ...]
    check_every: int
    _host_steps: int
    _ids_cache: dict[tuple[int, ...], torch.Tensor]
    _field_defaults: dict[str, torch.Tensor]
    views: SimViews | NativeViews  # the backend's (module docstring)

    def _init_common(
        self,
        robot,
        num_worlds: int,
        decimation: int,
        qvel_limit: float,
        check_every: int,
        randomized_fields,
    ) -> None:
        """What every backend sets up alike: the robot, the worlds, the two time steps, the
        divergence limit, the check schedule and which MuJoCo fields are per world."""
        self.robot = robot
        self.num_worlds = int(num_worlds)
        self.decimation = int(decimation)
        self.physics_dt = float(robot.model.opt.timestep)
        self.dt = self.physics_dt * self.decimation
        self.qvel_limit = float(qvel_limit)
        self.check_every = int(check_every)  # policy steps between automatic overflow checks
        self._host_steps = 0
        self._ids_cache = {}
        self.randomized_fields = tuple(randomized_fields)

    # -----------------------------------------------------------------------------------------
    # Selections and index tensors.

    def selection(self, worlds) -> torch.Tensor:
        """Worlds as ``olaf.worlds`` takes them: a bool mask (nworld,) stays a mask (values for all
        worlds, the mask picks; no host sync), an index tensor/array/list becomes long indices,
        None is all worlds (indices)."""
        return W.as_selection(worlds, self.num_worlds, self.torch_device)

    def _device_ids(self, ids) -> torch.Tensor:
        """Element or address indices as a long device tensor; host lists and arrays are copied
        once and cached (a copy to the GPU inside the step would be a host sync)."""
        if isinstance(ids, torch.Tensor):
            return ids.to(self.torch_device).long().reshape(-1)
        if isinstance(ids, (list, tuple)) and all(isinstance(i, int) for i in ids):
            key = tuple(ids)  # plain ints: no numpy (compiled code traces this as a constant)
        else:
            key = tuple(int(i) for i in np.asarray(ids).reshape(-1))
        cached = self._ids_cache.get(key)
        if cached is None:
            cached = self._ids_cache[key] = torch.tensor(
                key, dtype=torch.long, device=self.torch_device
            )
        return cached

    # -----------------------------------------------------------------------------------------
    # The step's host side.

    def set_targets(self, q_target: torch.Tensor) -> None:
        """New backbone joint position targets (nworld, 15), rad, for the next step."""
        self.views.q_target.copy_(q_target)

    def step(self, q_target: torch.Tensor | None = None) -> None:
        """Advance one policy step (decimation physics substeps), optionally with new targets.

        No host sync, except the overflow check every ``check_every`` steps (none with 0)."""
        self.advance(q_target)
        self.count_step()

    def advance(self, q_target: torch.Tensor | None = None) -> None:
        raise NotImplementedError

    def check(self, raise_on_overflow: bool = True) -> torch.Tensor:
        raise NotImplementedError

    def count_step(self) -> None:
        """The host side of ``step``: count it, and run the periodic overflow check."""
        self._host_steps += 1
        if self.check_every and self._host_steps % self.check_every == 0:
            self.check()  # one host sync every check_every steps: overflows never pass silently

    def set_external_wrench(self, body_ids, force=None, torque=None, worlds=None) -> None:
        """Set (not add) force and/or torque (n_worlds, n_bodies, 3), N and N m, world axes, at the
        bodies' CoM; it persists until changed (pushes: set, then zero later)."""
        sel = self.selection(worlds)
        b = self._device_ids(body_ids)
        x = self.views.xfrc_applied
        with torch.no_grad():
            for part, value in ((slice(0, 3), force), (slice(3, 6), torque)):
                if value is not None:
                    value = torch.as_tensor(value, dtype=x.dtype, device=self.torch_device)
                    W.assign(x[..., part], sel, value, cols=b)

    def diverged_report(self) -> list[tuple[int, int]]:
        """(world, step) pairs of the flagged worlds (host sync)."""
        mask = self.views.diverged.cpu().numpy()
        steps = self.views.diverged_step.cpu().numpy()
        return [(int(w), int(steps[w])) for w in np.flatnonzero(mask)]

    # -----------------------------------------------------------------------------------------
    # Per-world fields (absolute values; defaults kept).

    @property
    def field_names(self) -> tuple[str, ...]:
        return self.randomized_fields + PARAM_NAMES

    def _field_view(self, name: str) -> torch.Tensor:
        raise NotImplementedError

    def _unknown_field(self, name: str) -> KeyError:
        return KeyError(
            f"{name!r} is not a per-world field of this simulator; add it to randomized_fields "
            f"(batched at construction). Per-world fields: {self.field_names}"
        )

    def get_field(self, name: str) -> torch.Tensor:
        """The per-world values (nworld, n, ...) of a field, as a view."""
        return self._field_view(name)

    def field_default(self, name: str) -> torch.Tensor:
        return self._field_defaults[name]

    def reset_field_to_default(self, name: str, worlds=None, update_constants: bool = True) -> None:
        self.set_field(name, worlds, self._field_defaults[name], update_constants=update_constants)

    def set_field(
        self, name: str, worlds, values, element_ids=None, update_constants: bool = True
    ) -> None:
        raise NotImplementedError

    def _assign_field(self, name: str, sel: torch.Tensor, values, element_ids) -> torch.Tensor:
        """The write every backend's ``set_field`` starts with: absolute ``values`` into field
        ``name`` at the selection (and elements). Returns the field's view."""
        view = self._field_view(name)
        values = torch.as_tensor(values, dtype=view.dtype, device=self.torch_device)
        el = None if element_ids is None else self._device_ids(element_ids)
        with torch.no_grad():
            W.assign(view, sel, values, cols=el)
        return view
