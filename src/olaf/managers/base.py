"""What the managers share: finding a term's function by name, binding its parameters."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from types import ModuleType

from olaf.config import ConfigError


def public_functions(module: ModuleType) -> dict[str, Callable]:
    """The term functions a module offers: its public functions taking ``env`` first."""
    out = {}
    for name, fn in vars(module).items():
        if name.startswith("_") or not inspect.isfunction(fn) or fn.__module__ != module.__name__:
            continue
        params = list(inspect.signature(fn).parameters)
        if params and params[0] == "env":
            out[name] = fn
    return out


def resolve_term(module: ModuleType, kind: str, name: str, func: str, params: dict) -> Callable:
    """The function for a config entry, with its parameters checked against its signature."""
    known = public_functions(module)
    key = func or name
    if key not in known:
        raise ConfigError(f"unknown {kind} term {key!r}; known: {', '.join(sorted(known))}")
    fn = known[key]
    sig = inspect.signature(fn)
    accepted = [p for p in list(sig.parameters)[1:]]
    for p in params:
        if p not in accepted:
            raise ConfigError(
                f"{kind} term {name!r}: unknown parameter {p!r} "
                f"(accepts: {', '.join(accepted) or 'none'})"
            )
    return fn
