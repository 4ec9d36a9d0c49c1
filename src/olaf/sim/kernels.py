"""Warp kernels of the simulator's substep loop: contact flags, foot velocity changes, health.

All of them run inside the captured policy step, so they read device arrays only and never ask
the host anything.
"""

from typing import no_type_check

import warp as wp

# Geom roles (bit flags), set per geom once from the robot's name maps.
GROUND = 1  # static world geoms (floor, terrain)
LEFT_FOOT = 2
RIGHT_FOOT = 4
TERMINATION = 8  # torso, head, upper legs, arms: ground contact ends an episode

_CONTACT_CONSTRAINT = 1  # mjw.ContactType.CONSTRAINT: a contact the solver acts on

# Kernels are Warp code, not Python: their parameters are annotated with Warp's array(dtype=...)
# calls and value types, which are no static types, and Warp's stubs cannot type kernel bodies,
# so each @wp.kernel (and the @wp.func taking a spatial_vector) is also @no_type_check (which
# only sets an attribute Warp never reads) to keep mypy out of them.


@wp.func
def touches(role1: int, role2: int, a: int, b: int) -> bool:
    """True if one geom has role a and the other role b."""
    return ((role1 & a) != 0 and (role2 & b) != 0) or ((role1 & b) != 0 and (role2 & a) != 0)


@wp.kernel
@no_type_check
def contact_flags(
    nacon: wp.array(dtype=int),
    contact_geom: wp.array(dtype=wp.vec2i),
    contact_worldid: wp.array(dtype=int),
    contact_dist: wp.array(dtype=float),
    contact_includemargin: wp.array(dtype=float),
    contact_type: wp.array(dtype=int),
    geom_role: wp.array(dtype=int),
    # Out (set to True, never cleared here; zeroed at the start of each policy step):
    foot_contact: wp.array2d(dtype=wp.bool),
    foot_foot_contact: wp.array(dtype=wp.bool),
    termination_contact: wp.array(dtype=wp.bool),
):
    """One thread per contact slot: mark the world's foot/ground, foot/foot, body/ground flags."""
    c = wp.tid()
    if c >= nacon[0]:
        return
    if (contact_type[c] & _CONTACT_CONSTRAINT) == 0 or contact_dist[c] >= contact_includemargin[c]:
        return
    g = contact_geom[c]
    if g[0] < 0 or g[1] < 0:
        return
    r1 = geom_role[g[0]]
    r2 = geom_role[g[1]]
    w = contact_worldid[c]
    # Several threads may write True to the same flag: the race is benign.
    if touches(r1, r2, GROUND, LEFT_FOOT):
        foot_contact[w, 0] = True
    if touches(r1, r2, GROUND, RIGHT_FOOT):
        foot_contact[w, 1] = True
    if touches(r1, r2, LEFT_FOOT, RIGHT_FOOT):
        foot_foot_contact[w] = True
    if touches(r1, r2, GROUND, TERMINATION):
        termination_contact[w] = True


@wp.func
@no_type_check
def point_velocity_z(cvel: wp.spatial_vector, point: wp.vec3, com: wp.vec3) -> float:
    """Vertical velocity of a point of a body from MuJoCo's com-based cvel = [omega; v_com]."""
    omega = wp.spatial_top(cvel)
    v = wp.spatial_bottom(cvel) + wp.cross(omega, point - com)
    return v[2]


@wp.kernel
@no_type_check
def foot_velocity(
    first: bool,
    init: bool,
    foot_body: wp.array(dtype=int),
    foot_site: wp.array(dtype=int),
    body_rootid: wp.array(dtype=int),
    cvel: wp.array2d(dtype=wp.spatial_vector),
    subtree_com: wp.array2d(dtype=wp.vec3),
    site_xpos: wp.array2d(dtype=wp.vec3),
    dv_max: wp.array(dtype=float),
    # In/out (nworld, 2):
    foot_vz: wp.array2d(dtype=float),
    dvz_sq_sum: wp.array2d(dtype=float),
    dvz_sq_clipped_sum: wp.array2d(dtype=float),
):
    """Sole vertical velocity; accumulate dv_z^2 and min(dv_z^2, dv_max^2) against the last read.

    ``init`` only records the velocity (after a reset); ``first`` starts new sums.
    """
    w, f = wp.tid()
    b = foot_body[f]
    vz = point_velocity_z(cvel[w, b], site_xpos[w, foot_site[f]], subtree_com[w, body_rootid[b]])
    if init:
        foot_vz[w, f] = vz
        return
    dv = vz - foot_vz[w, f]
    dv2 = dv * dv
    clipped = wp.min(dv2, dv_max[0] * dv_max[0])
    if first:
        dvz_sq_sum[w, f] = dv2
        dvz_sq_clipped_sum[w, f] = clipped
    else:
        dvz_sq_sum[w, f] = dvz_sq_sum[w, f] + dv2
        dvz_sq_clipped_sum[w, f] = dvz_sq_clipped_sum[w, f] + clipped
    foot_vz[w, f] = vz


@wp.kernel
@no_type_check
def check_health(
    nq: int,
    nv: int,
    qvel_limit: float,
    qpos: wp.array2d(dtype=float),
    qvel: wp.array2d(dtype=float),
    step_count: wp.array(dtype=int),
    # Sticky per world until a reset clears them:
    diverged: wp.array(dtype=wp.bool),
    diverged_step: wp.array(dtype=int),
):
    """Flag worlds whose state is not finite or whose speed exceeds qvel_limit (a blow-up)."""
    w = wp.tid()
    bad = bool(False)  # noqa: UP018 (warp: a mutable local needs its type constructor)
    for i in range(nq):
        if not wp.isfinite(qpos[w, i]):
            bad = True
    for i in range(nv):
        v = qvel[w, i]
        if not wp.isfinite(v) or wp.abs(v) > qvel_limit:
            bad = True
    if bad and not diverged[w]:
        diverged[w] = True
        diverged_step[w] = step_count[0]


@wp.kernel
@no_type_check
def count_step(step_count: wp.array(dtype=int)):
    step_count[0] = step_count[0] + 1
