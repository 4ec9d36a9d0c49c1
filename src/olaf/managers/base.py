"""What the managers share: finding a term by name, binding and checking its parameters.

A term is a function ``fn(env, [env_ids,] **params)`` or a class built once per task as
``cls(env, **params)`` whose instances are called like the function (``term(env, [env_ids])``)
and may have ``reset(env_ids)`` for state kept per world. A config entry names it by
``func``: a name in the manager's own term module (``olaf.terms.rewards`` for rewards, ...; a
class ``ImpactReduction`` is named ``impact_reduction``), or ``"package.module:name"`` for a
term that lives anywhere else. Without ``func`` the entry's own name is the term's name.

Parameters are checked against the signature when the task is built: an unknown one, or a
required one not given, is a ConfigError naming the term. A parameter annotated ``JointIds``
takes a joint selection in the config (a group such as ``legs``, a list of joint names, or a
regular expression over them, ``olaf.terms.selection``) and the term receives the backbone
indices it selects; one annotated ``BodyIds`` takes body names or a pattern and receives body
ids.
"""

from __future__ import annotations

import inspect
import re
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

from olaf.config import ConfigError, import_named
from olaf.terms.selection import BODY_SELECTION, JOINT_SELECTION, select_bodies, select_joints


def snake_case(name: str) -> str:
    """``ImpactReduction`` -> ``impact_reduction``: how a class term is named in a config."""
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


def _takes_env(fn: Callable, at: int = 0) -> bool:
    """``env`` is the parameter at position ``at`` (0 for a function, 1 for ``__init__``)."""
    params = list(inspect.signature(fn).parameters)
    return len(params) > at and params[at] == "env"


def public_terms(module: ModuleType) -> dict[str, Callable | type]:
    """The terms a module offers: its public functions taking ``env`` first, and its public
    classes built from ``env`` and called on it (named in snake case)."""
    out: dict[str, Callable | type] = {}
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj) and _takes_env(obj):
            out[name] = obj
        elif inspect.isclass(obj) and "__call__" in vars(obj) and _takes_env(obj.__init__, 1):
            out[snake_case(name)] = obj
    return out


def _import_term(kind: str, name: str, spec: str) -> Callable | type:
    obj = import_named(spec, f"{kind} term {name!r}")
    if not callable(obj):
        raise ConfigError(f"{kind} term {name!r}: {spec!r} is not a function or a class")
    return obj


def find_term(module: ModuleType, kind: str, name: str, func: str) -> Callable | type:
    """The function or class a config entry names (see the module docstring)."""
    key = func or name
    if ":" in key:
        return _import_term(kind, name, key)
    known = public_terms(module)
    if key not in known:
        raise ConfigError(f"unknown {kind} term {key!r}; known: {', '.join(sorted(known))}")
    return known[key]


def _signature(obj: Callable | type, leading: int) -> tuple[list[inspect.Parameter], dict]:
    """The parameters a config may set (after ``env`` and ``leading`` more), with their
    annotations resolved (the term modules use postponed annotations)."""
    # a class takes (self, env) when built, a function (env, *leading) when called
    fn, skip = (obj.__init__, 2) if inspect.isclass(obj) else (obj, 1 + leading)
    try:
        hints = typing.get_type_hints(fn, include_extras=True)
    except Exception:  # a term annotated with names its module cannot resolve: no selections
        hints = {}
    params = list(inspect.signature(fn).parameters.values())[skip:]
    return [p for p in params if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)], hints


# annotation marker -> how a config's selection becomes index tensors
SELECTIONS = {JOINT_SELECTION: select_joints, BODY_SELECTION: select_bodies}


def _selection(annotation: Any):
    """The resolver for a parameter annotated ``JointIds`` or ``BodyIds``, else None."""
    for marker in getattr(annotation, "__metadata__", ()):
        if marker in SELECTIONS:
            return SELECTIONS[marker]
    return None


def bind_params(obj, kind: str, name: str, params: dict, env, leading: int = 0) -> dict:
    """The term's keyword arguments: ``params`` checked against its signature, joint
    and body selections (given or defaulted) resolved to index tensors on the env's device."""
    accepted, hints = _signature(obj, leading)
    names = [p.name for p in accepted]
    for p in params:
        if p not in names:
            accepts = ", ".join(names) or "none"
            raise ConfigError(f"{kind} term {name!r}: unknown parameter {p!r} (accepts: {accepts})")
    bound = dict(params)
    for p in accepted:
        if p.name not in bound and p.default is inspect.Parameter.empty:
            raise ConfigError(f"{kind} term {name!r}: parameter {p.name!r} is required")
        select = _selection(hints.get(p.name))
        if select is not None:
            value = bound.get(p.name, p.default)
            where = f"{kind} term {name!r}, parameter {p.name!r}"
            bound[p.name] = select(env.robot, value, env.device, where)
    return bound


@dataclass
class Term:
    """A term bound to its parameters: ``term(env, *args)`` evaluates it."""

    name: str
    fn: Callable
    params: dict = field(default_factory=dict)

    def __call__(self, env, *args):
        return self.fn(env, *args, **self.params)

    @property
    def stateful(self) -> bool:
        return callable(getattr(self.fn, "reset", None))

    def reset(self, env_ids) -> None:
        reset = getattr(self.fn, "reset", None)
        if reset is not None:
            reset(env_ids)


def resolve_term(
    module: ModuleType,
    kind: str,
    name: str,
    func: str,
    params: dict,
    env,
    leading: int = 0,
    build: bool = True,
) -> Term | None:
    """A config entry as a ready term: found, its parameters checked and bound, a class term
    built (once, for this env). ``leading``: positional arguments after ``env`` that the
    manager passes (events: the selected worlds). ``build=False``: checked only (a term the
    config switches off is still a known term with valid parameters), None returned."""
    obj = find_term(module, kind, name, func)
    bound = bind_params(obj, kind, name, params, env, leading)
    if not build:
        return None
    if isinstance(obj, type):  # a class term (inspect.isclass's test, which mypy narrows by)
        return Term(name, obj(env, **bound))
    return Term(name, obj, bound)
