"""A selection of worlds: an index tensor or a bool mask over all worlds.

Everything that resets or randomizes "some worlds" (event terms, ``CommandManager.sample``,
``OlafEnv.reset_worlds``, ``Simulator.reset`` / ``set_field``, ...) takes either form:

- indices, a long tensor (n,): values come with n rows and are written into those rows
  (``dst[ids] = value``);
- a mask, a bool tensor (num_worlds,): values come with one row per world (computed for all of
  them) and the mask picks the rows that change (``torch.where(mask, value, dst)``).

The mask form never asks the device how many worlds are selected, so ``OlafEnv.step`` resets
its finished worlds without a host synchronisation; the index form is what scripts, tests and
evaluation pass. ``count`` is the number of rows the values must have in either case: it is
shape-based (``len(ids)`` or the number of worlds), never a device read. ``uniform`` draws the
per-world values those writes take (one kernel each: the by-mask reset draws for every world).
"""

from __future__ import annotations

import torch


def is_mask(sel: torch.Tensor) -> bool:
    return sel.dtype == torch.bool


def count(sel: torch.Tensor) -> int:
    """Rows the values for this selection have: len(ids), or every world for a mask."""
    return sel.shape[0]


def take(src: torch.Tensor, sel: torch.Tensor) -> torch.Tensor:
    """The rows of ``src`` that go with the values of this selection: ``src[ids]`` (a copy) or,
    for a mask, ``src`` itself (all rows)."""
    return src if is_mask(sel) else src[sel]


def _rows(mask: torch.Tensor, ndim: int) -> torch.Tensor:
    return mask.reshape(-1, *([1] * (ndim - 1)))


def assign(dst: torch.Tensor, sel: torch.Tensor, value, cols: torch.Tensor | None = None) -> None:
    """``dst[sel] = value`` in place (``dst[sel, cols]`` with column indices along dim 1).

    value broadcasts to (count(sel), ...) as with index assignment; with a mask it has one row
    per world (or none: a scalar or one row for all) and only the masked rows change.
    """
    if not is_mask(sel):
        if cols is None:
            dst[sel] = value
        else:
            dst[sel[:, None], cols[None, :]] = value
        return
    if cols is None:
        # written in place: one kernel per assignment, not a where and a copy (the by-mask
        # reset assigns every field of every world each step)
        if isinstance(value, bool | int | float):
            dst.masked_fill_(_rows(sel, dst.ndim), value)
        elif isinstance(value, torch.Tensor) and value.dtype == dst.dtype:
            torch.where(_rows(sel, dst.ndim), value, dst, out=dst)
        else:  # another dtype: copy_ casts
            dst.copy_(torch.where(_rows(sel, dst.ndim), value, dst))
    else:
        cur = dst[:, cols]
        dst[:, cols] = torch.where(_rows(sel, cur.ndim), value, cur)


def uniform(n_or_shape, bounds, device) -> torch.Tensor:
    """Uniform samples in [low, high) for config bounds (Python numbers): one kernel, not the
    three of low + (high - low) * rand (the by-mask reset draws its events and commands for
    every world, every step)."""
    # either order, as low + (high - low) * rand allowed (a noise amplitude may be negative)
    lo, hi = sorted((float(bounds[0]), float(bounds[1])))
    shape = (n_or_shape,) if isinstance(n_or_shape, int) else tuple(n_or_shape)
    return torch.empty(shape, device=device).uniform_(lo, hi)


def as_selection(worlds, num_worlds: int, device) -> torch.Tensor:
    """A selection from a bool mask (num_worlds,), indices (tensor, array, list), or None (all
    worlds, as indices). Checks a mask's shape; leaves the values on the device."""
    if worlds is None:
        return torch.arange(num_worlds, device=device)
    sel = torch.as_tensor(worlds, device=device)
    if is_mask(sel):
        if sel.shape != (num_worlds,):
            raise ValueError(f"world mask must have shape ({num_worlds},), got {tuple(sel.shape)}")
        return sel
    return sel.long().reshape(-1)
