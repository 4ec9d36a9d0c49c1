"""The Warp backend's per-step device arrays besides MuJoCo-Warp's own: the accumulators (contact
flags, sole velocity changes) and the health flags, and the launches of ``kernels`` that fill
them inside the captured policy step (device arrays only: no host synchronisation).

Allocated once: the captured graph keeps their pointers, and torch reads them through zero-copy
views (``step_accumulators``, the health fields of ``SimViews``).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from olaf.sim import kernels
from olaf.sim.views import StepAccumulators


def geom_roles(model, robot) -> np.ndarray:
    """Per geom its ``kernels`` role bits: static colliding world geoms are ground; the feet and
    the termination shells as the robot names them."""
    role = np.zeros(model.ngeom, dtype=np.int32)
    collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    role[(model.geom_bodyid == 0) & collides] |= kernels.GROUND
    role[robot.foot_geom_ids("left")] |= kernels.LEFT_FOOT
    role[robot.foot_geom_ids("right")] |= kernels.RIGHT_FOOT
    role[robot.termination_geom_ids] |= kernels.TERMINATION
    return role


class AccumulatorArrays:
    """Device arrays the substep loop's kernels write, ``num_worlds`` rows each."""

    def __init__(self, mj_model, robot, num_worlds: int, device, impact_dv_max: float):
        n, dev = num_worlds, device
        self.num_worlds = n
        self.geom_role = wp.array(geom_roles(mj_model, robot), dtype=int, device=dev)
        self.foot_body = wp.array(robot.foot_body_ids.astype(np.int32), dtype=int, device=dev)
        self.foot_site = wp.array(robot.foot_site_ids.astype(np.int32), dtype=int, device=dev)
        self.dv_max = wp.array([impact_dv_max], dtype=float, device=dev)

        self.foot_vz = wp.zeros((n, 2), dtype=float, device=dev)
        self.dvz_sq = wp.zeros((n, 2), dtype=float, device=dev)
        self.dvz_sq_clipped = wp.zeros((n, 2), dtype=float, device=dev)
        self.foot_contact = wp.zeros((n, 2), dtype=wp.bool, device=dev)
        self.foot_foot = wp.zeros(n, dtype=wp.bool, device=dev)
        self.term_contact = wp.zeros(n, dtype=wp.bool, device=dev)
        self.diverged = wp.zeros(n, dtype=wp.bool, device=dev)
        self.diverged_step = wp.full(n, -1, dtype=int, device=dev)
        self.step_count = wp.zeros(1, dtype=int, device=dev)

    def step_accumulators(self, pipeline) -> StepAccumulators:
        """Torch views of the accumulators, the pipeline's per-step torque and thermal outputs
        included."""
        t = wp.to_torch
        return StepAccumulators(
            foot_dvz_sq=t(self.dvz_sq),
            foot_dvz_sq_clipped=t(self.dvz_sq_clipped),
            foot_vz=t(self.foot_vz),
            foot_contact=t(self.foot_contact),
            foot_foot_contact=t(self.foot_foot),
            termination_contact=t(self.term_contact),
            torque=pipeline.torque,
            torque_sq_mean=pipeline.torque_sq_mean,
            temperature_rate=pipeline.temperature_rate,
        )

    # -----------------------------------------------------------------------------------------
    # Launches (inside the captured policy step).

    def clear_contacts(self) -> None:
        """The contact flags cover one policy step: cleared before its first substep."""
        self.foot_contact.zero_()
        self.foot_foot.zero_()
        self.term_contact.zero_()

    def launch_contact_flags(self, data) -> None:
        d = data
        wp.launch(
            kernels.contact_flags,
            dim=d.naconmax,
            inputs=[
                d.nacon,
                d.contact.geom,
                d.contact.worldid,
                d.contact.dist,
                d.contact.includemargin,
                d.contact.type,
                self.geom_role,
            ],
            outputs=[self.foot_contact, self.foot_foot, self.term_contact],
        )

    def launch_foot_velocity(self, model, data, first: bool, init: bool = False) -> None:
        d = data
        wp.launch(
            kernels.foot_velocity,
            dim=(self.num_worlds, 2),
            inputs=[
                first,
                init,
                self.foot_body,
                self.foot_site,
                model.body_rootid,
                d.cvel,
                d.subtree_com,
                d.site_xpos,
                self.dv_max,
            ],
            outputs=[self.foot_vz, self.dvz_sq, self.dvz_sq_clipped],
        )

    def launch_health(self, model, data, qvel_limit: float) -> None:
        """Flag the worlds that diverged in this step, then count the step."""
        wp.launch(
            kernels.check_health,
            dim=self.num_worlds,
            inputs=[model.nq, model.nv, qvel_limit, data.qpos, data.qvel, self.step_count],
            outputs=[self.diverged, self.diverged_step],
        )
        wp.launch(kernels.count_step, dim=1, inputs=[self.step_count])
