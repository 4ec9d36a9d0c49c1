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

from collections.abc import Callable, Iterable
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


# ---------------------------------------------------------------------------------------------
# A person at the keyboard.

KEY_AXES = {  # key: (axis, direction); the sticks as JoystickMapping reads them
    "w": ("left_y", 1.0),  # walking: forward; standing: lean forward
    "s": ("left_y", -1.0),
    "a": ("left_x", -1.0),  # walking: turn left; standing: torso yaw left
    "d": ("left_x", 1.0),
    "i": ("right_y", 1.0),  # gaze up
    "k": ("right_y", -1.0),
    "j": ("right_x", -1.0),  # gaze left
    "l": ("right_x", 1.0),
    "q": ("left_trigger", 1.0),  # walking: sidestep left; standing: lower
    "e": ("right_trigger", 1.0),
}
KEY_HELP = (
    "keys: w/s a/d left stick (walk: speed, turn; stand: lean, torso yaw), i/k j/l gaze, "
    "q/e triggers (sidestep, height), space walk/stand, 1-9 play a clip, x stop"
)


@dataclass
class KeyboardSource:
    """Puppeteering from a terminal. A terminal reports key presses (repeated while a key is
    held) but no releases, so a press drives its axis to full deflection and holds it
    ``hold_s`` after the last press; axes move at most ``rate`` per second, as a thumb on a
    stick does. Space switches between walking and standing, a digit plays the n-th of
    ``clips``, x stops the show.

    ``keys``: a callable returning the characters typed since its last call (``TerminalKeys``);
    None: only what ``press`` feeds (tests, other front ends)."""

    clips: list[str] = field(default_factory=list)
    keys: Callable[[], Iterable[str]] | None = None
    hold_s: float = 0.7  # past the usual key-repeat delay (0.5-0.66 s), so a held key holds
    rate: float = 4.0
    duration: float = 3600.0
    background: list[str] = field(default_factory=list)
    name: str = "keyboard"

    def __post_init__(self) -> None:
        self._last_press: dict[str, float] = {}  # axis -> (time of its last press)
        self._target: dict[str, float] = {}
        self._value = {a: 0.0 for pair in AXES.values() for a in pair}
        self._t = 0.0
        self._queue: list[ShowCommand] = []
        self._mode = "stand"

    def press(self, t: float, key: str) -> None:
        """A key typed at show time t."""
        if key in KEY_AXES:
            axis, direction = KEY_AXES[key]
            self._last_press[axis] = t
            self._target[axis] = direction
        elif key == " ":
            self._mode = "walk" if self._mode == "stand" else "stand"
            self._queue.append(ShowCommand(t, self._mode))
        elif key.isdigit() and 1 <= int(key) <= len(self.clips):
            self._queue.append(ShowCommand(t, "play", self.clips[int(key) - 1]))
        elif key == "x":  # not Esc: the arrow keys send escape sequences
            self._queue.append(ShowCommand(t, "stop"))

    def _poll(self, t: float) -> None:
        if self.keys is not None:
            for key in self.keys():
                self.press(t, key)

    def read(self, t: float) -> JoystickState:
        self._poll(t)
        dt, self._t = max(t - self._t, 0.0), t
        for axis in self._value:
            held = t - self._last_press.get(axis, -np.inf) <= self.hold_s
            target = self._target.get(axis, 0.0) if held else 0.0
            step = self.rate * dt
            v = self._value[axis]
            self._value[axis] = v + max(-step, min(step, target - v))
        return JoystickState(**self._value)

    def commands(self, t_prev: float, t: float) -> list[ShowCommand]:
        self._poll(t)
        due = [c for c in self._queue if c.time <= t]
        self._queue = [c for c in self._queue if c.time > t]
        return due


class TerminalKeys:
    """``with TerminalKeys() as keys:`` the terminal in cbreak mode (keys arrive as typed, not
    echoed); ``keys()`` returns what was typed since the last call, without waiting."""

    def __enter__(self):
        import sys
        import termios
        import tty

        self._fd = sys.stdin.fileno()
        self._saved = termios.tcgetattr(self._fd)
        tty.setcbreak(self._fd)
        return self

    def __call__(self) -> str:
        import os
        import select

        out = ""
        while select.select([self._fd], [], [], 0)[0]:
            chunk = os.read(self._fd, 64)
            if not chunk:  # the terminal hung up: readable forever, nothing more to read
                break
            out += chunk.decode(errors="ignore")
        return out

    def __exit__(self, *exc):
        import termios

        termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)
