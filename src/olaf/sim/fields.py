"""Which MuJoCo-Warp model fields can be randomized per world, and what changing them implies.

MuJoCo-Warp 4 stores most model arrays with a leading batch dimension that kernels index as
``worldid % shape[0]``; ``mjw.put_model(mjm, batch_sizes={field: nworld})`` allocates that
dimension per world for the listed fields (the rest stay shared, size 1). A field must be batched
when the model is put on the device, because the captured CUDA graph keeps its pointer.

Some fields feed constants MuJoCo derives once (``mj_setConst``): body masses give subtree masses
(used by ``com_pos``) and, with inertias, armature and centres of mass, the inverse weights that
scale constraint impedance. ``mjw.set_const`` recomputes them, per world, which needs the derived
arrays batched too.
"""

from mujoco_warp import SetConstGroup

# Derived per-world constants set_const writes when inertial properties change.
_INERTIA_DERIVED = ("body_invweight0", "dof_invweight0", "actuator_acc0", "tendon_invweight0")

# field -> (set_const groups to rerun after a change, derived fields that must be batched with it)
MODEL_FIELDS: dict[str, tuple[SetConstGroup, tuple[str, ...]]] = {
    "geom_friction": (SetConstGroup.NONE, ()),
    "geom_solref": (SetConstGroup.NONE, ()),
    "body_mass": (
        SetConstGroup.FIXED | SetConstGroup.INERT0,
        ("body_subtreemass", *_INERTIA_DERIVED),
    ),
    "body_ipos": (SetConstGroup.INERT0, _INERTIA_DERIVED),
    "body_inertia": (SetConstGroup.INERT0, _INERTIA_DERIVED),
    "dof_damping": (SetConstGroup.NONE, ()),
    "dof_armature": (SetConstGroup.INERT0, _INERTIA_DERIVED),
    "dof_frictionloss": (SetConstGroup.NONE, ()),
}

# Inertial fields: a change needs mj_setConst (subtree masses, inverse weights) for that world
# (C MuJoCo; MuJoCo-Warp's set_const reruns the groups above).
INERTIAL_FIELDS = frozenset(name for name, (groups, _) in MODEL_FIELDS.items() if int(groups))

# What the simulator batches unless told otherwise: the list (friction, mass, centre of
# mass, damping, armature) plus static friction. Actuator gains and limits are not MuJoCo fields
# here: they live in the actuator pipeline's own per-world arrays (olaf.actuators.PARAM_NAMES).
DEFAULT_RANDOMIZED = (
    "geom_friction",
    "body_mass",
    "body_ipos",
    "dof_damping",
    "dof_armature",
    "dof_frictionloss",
)


def check_randomizable(fields) -> None:
    """KeyError naming the first field that no backend can give one value per world."""
    for name in fields:
        if name not in MODEL_FIELDS:
            raise KeyError(
                f"model field {name!r} is not randomizable; known: {sorted(MODEL_FIELDS)}"
            )


def batch_sizes(fields, num_worlds: int, model) -> dict[str, int]:
    """put_model batch sizes for the randomized fields and the derived constants they need."""
    check_randomizable(fields)
    out = {}
    for name in fields:
        out[name] = num_worlds
        for derived in MODEL_FIELDS[name][1]:
            if getattr(model, derived).size:  # e.g. no tendons: nothing to batch
                out[derived] = num_worlds
    return out


def set_const_groups(fields) -> SetConstGroup:
    groups = SetConstGroup.NONE
    for name in fields:
        groups |= MODEL_FIELDS[name][0]
    return groups
