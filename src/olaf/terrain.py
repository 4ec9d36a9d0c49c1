"""Terrain: the flat floor of olaf.xml, or a mildly rough heightfield in its place.

The rough terrain is a sum of smooth random bumps on a square grid (deterministic per seed).
``height_at`` gives the ground height under any (x, y) in batched torch, from the same grid the
physics uses, so the critic's height samples and the foot heights match what MuJoCo collides with.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import torch

from olaf.robot import Robot
from olaf.tasks import TerrainCfg

# Critic height samples: a 3 x 3 grid of 5 cm pitch around each sample point.
_OFFSETS = torch.tensor([(dx, dy) for dx in (-0.05, 0.0, 0.05) for dy in (-0.05, 0.0, 0.05)])


def rough_heights(
    size_m: float, resolution_m: float, roughness_m: float, bump_size_m: float, seed: int
):
    """(n, n) heights in [0, roughness]: smoothed noise, zero-mean flattened at the centre."""
    n = int(round(size_m / resolution_m)) + 1
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((n, n))
    # Smooth with a separable Gaussian of width ~bump_size.
    sigma = max(bump_size_m / resolution_m / 2.0, 1.0)
    k = np.arange(-int(3 * sigma), int(3 * sigma) + 1)
    g = np.exp(-0.5 * (k / sigma) ** 2)
    g /= g.sum()
    for axis in (0, 1):
        noise = np.apply_along_axis(lambda v: np.convolve(v, g, mode="same"), axis, noise)
    h = noise - noise.min()
    h = roughness_m * h / max(h.max(), 1e-12)
    return h


@dataclasses.dataclass
class Terrain:
    cfg: TerrainCfg

    def __post_init__(self) -> None:
        c = self.cfg
        self.heights: np.ndarray | None = None
        if c.kind == "rough":
            self.heights = rough_heights(
                c.size_m, c.resolution_m, c.roughness_m, c.bump_size_m, c.seed
            )
        self._on_device: dict[tuple[str, torch.device], torch.Tensor] = {}

    @property
    def is_flat(self) -> bool:
        return self.heights is None

    def apply(self, robot: Robot) -> Robot:
        """The robot on this terrain: itself when flat, else a copy with a heightfield floor."""
        if self.is_flat:
            return robot
        assert self.heights is not None
        n = self.heights.shape[0]
        half = 0.5 * self.cfg.size_m
        top = max(float(self.heights.max()), 1e-3)
        normalized = (self.heights / top).astype(np.float32)
        lift = self._height_np(0.0, 0.0)

        def add_terrain(spec: mujoco.MjSpec) -> None:
            spec.add_hfield(
                name="terrain",
                size=[half, half, top, 0.05],
                nrow=n,
                ncol=n,
                userdata=normalized.ravel().tolist(),
            )
            floor = spec.geom("floor")
            floor.type = mujoco.mjtGeom.mjGEOM_HFIELD
            floor.hfieldname = "terrain"
            # Keyframes stand on z = 0: lift them onto the ground under the origin.
            for key in spec.keys:
                qpos = np.array(key.qpos)
                qpos[2] += lift
                key.qpos = qpos.tolist()

        robot = dataclasses.replace(robot, spec_edits=(*robot.spec_edits, add_terrain))
        model = robot.spec().compile()
        model.hfield_data[:] = normalized.ravel()
        return dataclasses.replace(robot, model=model)

    def _height_np(self, x: float, y: float) -> float:
        return float(self.height_at(torch.tensor([[x, y]], dtype=torch.float32))[0])

    def _cached_on(self, name: str, host, device) -> torch.Tensor:
        """``host`` (array or tensor) as float32 on ``device``, copied once per device (a copy
        from the host inside the step would be a sync on CUDA)."""
        key = name, torch.device(device)
        t = self._on_device.get(key)
        if t is None:
            t = self._on_device[key] = torch.as_tensor(host, dtype=torch.float32).to(key[1])
        return t

    def sample_offsets(self, device) -> torch.Tensor:
        """The (k, 2) grid of the height samples around each point."""
        return self._cached_on("sample_offsets", _OFFSETS, device)

    def height_at(self, xy: torch.Tensor) -> torch.Tensor:
        """Ground height (...,) under points xy (..., 2), bilinear on the heightfield grid."""
        if self.is_flat:
            return torch.zeros(xy.shape[:-1], dtype=xy.dtype, device=xy.device)
        h = self._cached_on("heights", self.heights, xy.device)
        n = h.shape[0]
        half = 0.5 * self.cfg.size_m
        # MuJoCo's hfield: row index along y, column along x, from -half to +half.
        u = ((xy[..., 0] + half) / self.cfg.size_m * (n - 1)).clamp(0, n - 1.001)
        v = ((xy[..., 1] + half) / self.cfg.size_m * (n - 1)).clamp(0, n - 1.001)
        c0, r0 = u.floor().long(), v.floor().long()
        fu, fv = u - c0, v - r0
        h00, h01 = h[r0, c0], h[r0, c0 + 1]
        h10, h11 = h[r0 + 1, c0], h[r0 + 1, c0 + 1]
        return (1 - fv) * ((1 - fu) * h00 + fu * h01) + fv * ((1 - fu) * h10 + fu * h11)
