"""Puppeteering input: the joystick interface and a scripted show that stands in for a person.

The runtime reads its operator through two calls (``JoystickSource``):

- ``read(t) -> JoystickState``: the analog sticks and triggers at show time t;
- ``commands(t_prev, t) -> [ShowCommand]``: button presses in (t_prev, t]: ``play`` a clip,
  switch to ``walk`` or ``stand``, set the ``background`` loops, ``stop`` the show.

``ShowScript`` implements both from a timeline file (robots/olaf/animations/shows/*.yaml)::

    name: demo
    duration: 40.0                        # s; the show stops here
    background: [breathing, eye_idle]     # loops playing from the start
    script:
      - {time: 1.0, do: play, clip: hello}
      - {time: 5.0, do: walk}
      - {time: 5.5, do: stick, left: [0.0, 0.75], ramp: 0.4}   # held until the next stick entry
      - {time: 8.0, do: stick, left: [0.0, 0.0]}
      - {time: 9.0, do: stand}

A stick entry moves the named axes (``left``/``right``: [x, y]; ``triggers``: [left, right])
linearly to the new values over ``ramp`` seconds (default 0.3) and holds them there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from olaf.runtime.animation import ANIMATIONS_DIR, AnimationError, JoystickState, read_file

SHOWS_DIR = ANIMATIONS_DIR / "shows"
ACTIONS = ("play", "walk", "stand", "stick", "background", "stop")
AXES = {
    "left": ("left_x", "left_y"),
    "right": ("right_x", "right_y"),
    "triggers": ("left_trigger", "right_trigger"),
}


@dataclass(frozen=True)
class ShowCommand:
    time: float
    action: str  # play | walk | stand | background | stop
    clip: str = ""
    clips: tuple[str, ...] = ()


class JoystickSource(Protocol):
    def read(self, t: float) -> JoystickState: ...

    def commands(self, t_prev: float, t: float) -> list[ShowCommand]: ...


@dataclass
class ShowScript:
    """A scripted timeline: commands at times and piecewise-linear stick axes."""

    name: str
    duration: float
    background: list[str] = field(default_factory=list)
    timeline: list[ShowCommand] = field(default_factory=list)
    axes: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, d: dict, source: str = "") -> ShowScript:
        where = source or d.get("name", "show")
        for key in d:
            if key not in ("name", "duration", "background", "script", "description"):
                raise AnimationError(f"{where}: unknown key {key!r}")
        timeline, keys = [], {a: [(0.0, 0.0)] for pair in AXES.values() for a in pair}
        entries = sorted(d.get("script") or [], key=lambda e: float(e["time"]))
        for e in entries:
            t, action = float(e["time"]), e.get("do")
            if action not in ACTIONS:
                raise AnimationError(f"{where}: at {t} s: 'do' must be one of {ACTIONS}")
            if action == "stick":
                ramp = float(e.get("ramp", 0.3))
                for group, names in AXES.items():
                    if group in e:
                        for axis, value in zip(names, e[group], strict=True):
                            prev = _value_at(keys[axis], t)
                            keys[axis] += [(t, prev), (t + max(ramp, 1e-6), float(value))]
                continue
            if action == "play" and not e.get("clip"):
                raise AnimationError(f"{where}: at {t} s: 'play' needs a clip")
            timeline.append(
                ShowCommand(t, action, str(e.get("clip", "")), tuple(e.get("clips", ())))
            )
        axes = {}
        for axis, k in keys.items():
            arr = np.array(sorted(k, key=lambda p: p[0]))
            axes[axis] = (arr[:, 0], arr[:, 1])
        return cls(
            name=str(d.get("name", Path(source).stem if source else "show")),
            duration=float(d.get("duration", max([c.time for c in timeline] + [0.0]) + 2.0)),
            background=list(d.get("background") or []),
            timeline=timeline,
            axes=axes,
        )

    @classmethod
    def load(cls, path: str | Path) -> ShowScript:
        path = Path(path)
        if not path.exists() and (SHOWS_DIR / f"{path}.yaml").exists():
            path = SHOWS_DIR / f"{path}.yaml"  # a show's name is enough
        return cls.from_dict(read_file(path), str(path))

    def read(self, t: float) -> JoystickState:
        return JoystickState(**{a: float(np.interp(t, *self.axes[a])) for a in self.axes})

    def commands(self, t_prev: float, t: float) -> list[ShowCommand]:
        return [c for c in self.timeline if t_prev < c.time <= t or (c.time == t == 0.0)]


def _value_at(keys: list[tuple[float, float]], t: float) -> float:
    k = np.array(sorted(keys, key=lambda p: p[0]))
    return float(np.interp(t, k[:, 0], k[:, 1]))


@dataclass
class IdleSource:
    """No operator: sticks centred, no commands (the robot stands and idles)."""

    duration: float = 10.0
    background: list[str] = field(default_factory=list)
    name: str = "idle"

    def read(self, t: float) -> JoystickState:
        return JoystickState()

    def commands(self, t_prev: float, t: float) -> list[ShowCommand]:
        return []
