"""The Animation Engine (paper, "Runtime"): background loops, triggered clips, joystick.

Three stages, applied in this order every policy tick to one pose over ``CHANNELS`` (the
functional space in which animation is authored):

1. Background animations: looped whole-body idles (breathing, eye saccades and blinks, small
   arm and neck adjustments). Additive offsets from the neutral pose; several loops of unrelated
   lengths play at once, so the idle does not visibly repeat.
2. Triggered animations: short clips (a spoken line with jaw motion, a wave) layered on top,
   faded in and out; ``absolute`` clips take over their channels by their fade weight,
   ``additive`` ones add. A clip can carry events (an audio trigger at a time in the clip).
3. Joystick: standing, the sticks add gaze (neck) and posture (torso orientation and height);
   walking, gaze and the path velocity.

The result is split into the control input g_t of the active policy and the show-function
targets (functional coordinates; ``olaf.runtime.show`` maps them to the servos).

Clip files (YAML or JSON) are documented in docs/runtime.md; in short::

    name: wave
    mode: absolute            # or additive
    loop: false               # true: a background loop
    blend_in: 0.3             # s, fade of the clip's weight in and out
    blend_out: 0.4
    interpolation: smooth     # default per channel: step | linear | smooth | cubic
    channels:
      right_shoulder_pitch: [[0.0, 0.0], [0.6, 1.1], [2.4, 1.1], [3.0, 0.0]]   # [time s, value]
      right_shoulder_swing: {interpolation: linear, keys: [[0.0, 0.0], [3.0, 0.0]]}
    events:
      - {time: 0.2, type: audio, name: hello.wav}
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from olaf.kinds import COMMAND_NAMES
from olaf.paths import ROBOTS_DIR
from olaf.robot import GROUPS

ANIMATIONS_DIR = ROBOTS_DIR / "olaf" / "animations"

NECK = ("neck_pitch", "neck_yaw", "neck_roll")
POSTURE = ("torso_roll", "torso_pitch", "torso_yaw", "torso_height")
PATH_VELOCITY = ("vx", "vy", "yaw_rate")
SHOW = GROUPS["show"]  # the show functions' functional joints (runtime.mechanisms.SHOW_JOINTS)
CHANNELS = SHOW + NECK + POSTURE + PATH_VELOCITY
CHANNEL_INDEX = {c: i for i, c in enumerate(CHANNELS)}
INTERPOLATIONS = ("step", "linear", "smooth", "cubic")


class AnimationError(ValueError):
    """A clip or show file that cannot be used (one line, naming the file and the key)."""


# ---------------------------------------------------------------------------------------------
# Keyframed channels and clips.


@dataclass(frozen=True)
class Channel:
    """One animated value: keys (time, value), held constant before the first and after the
    last key. ``smooth``: cubic ease in/out between keys (zero slope at every key, no
    overshoot); ``cubic``: Catmull-Rom through the keys (C1, may overshoot); ``linear``; ``step``.
    """

    times: np.ndarray
    values: np.ndarray
    interpolation: str = "smooth"

    def __call__(self, t: float) -> float:
        ts, vs = self.times, self.values
        if t <= ts[0] or len(ts) == 1:
            return float(vs[0])
        if t >= ts[-1]:
            return float(vs[-1])
        i = int(np.searchsorted(ts, t, side="right") - 1)
        h = ts[i + 1] - ts[i]
        u = (t - ts[i]) / h
        v0, v1 = vs[i], vs[i + 1]
        if self.interpolation == "step":
            return float(v0)
        if self.interpolation == "linear":
            return float(v0 + u * (v1 - v0))
        if self.interpolation == "smooth":
            return float(v0 + (v1 - v0) * u * u * (3 - 2 * u))
        # Catmull-Rom tangents (one-sided at the ends), cubic Hermite.
        m0 = _tangent(ts, vs, i)
        m1 = _tangent(ts, vs, i + 1)
        u2, u3 = u * u, u * u * u
        return float(
            (2 * u3 - 3 * u2 + 1) * v0
            + (u3 - 2 * u2 + u) * h * m0
            + (-2 * u3 + 3 * u2) * v1
            + (u3 - u2) * h * m1
        )


def _tangent(ts, vs, i) -> float:
    lo, hi = max(i - 1, 0), min(i + 1, len(ts) - 1)
    return float((vs[hi] - vs[lo]) / (ts[hi] - ts[lo]))


@dataclass(frozen=True)
class ClipEvent:
    time: float  # s in the clip
    type: str  # "audio", or any label the show wants logged
    name: str = ""


@dataclass(frozen=True)
class Clip:
    name: str
    channels: dict[str, Channel]
    duration: float
    mode: str = "absolute"  # "absolute" | "additive"
    loop: bool = False
    blend_in: float = 0.25
    blend_out: float = 0.25
    events: tuple[ClipEvent, ...] = ()

    def sample(self, t: float) -> dict[str, float]:
        """Channel values at clip time t (wrapped for loops)."""
        if self.loop:
            t = math.fmod(t, self.duration)
        return {name: ch(t) for name, ch in self.channels.items()}

    def weight(self, t: float) -> float:
        """Fade weight of a triggered clip at clip time t (0 outside it)."""
        if self.loop:
            return 1.0
        if t < 0 or t > self.duration:
            return 0.0
        w = 1.0
        if self.blend_in > 0:
            w = min(w, t / self.blend_in)
        if self.blend_out > 0:
            w = min(w, (self.duration - t) / self.blend_out)
        return _smoothstep(max(0.0, min(1.0, w)))

    @classmethod
    def from_dict(cls, d: dict, source: str = "") -> Clip:
        where = source or d.get("name", "clip")
        known = {
            "name", "mode", "loop", "blend_in", "blend_out", "interpolation", "channels",
            "events", "duration", "description",
        }  # fmt: skip
        unknown = set(d) - known
        if unknown:
            raise AnimationError(f"{where}: unknown keys {sorted(unknown)}; known: {sorted(known)}")
        default_interp = d.get("interpolation", "smooth")
        channels = {}
        for name, spec in (d.get("channels") or {}).items():
            if name not in CHANNEL_INDEX:
                raise AnimationError(
                    f"{where}: unknown channel {name!r}; channels are {', '.join(CHANNELS)}"
                )
            if isinstance(spec, dict):
                keys, interp = spec.get("keys"), spec.get("interpolation", default_interp)
            else:
                keys, interp = spec, default_interp
            if interp not in INTERPOLATIONS:
                raise AnimationError(
                    f"{where}: channel {name}: interpolation {interp!r} not in {INTERPOLATIONS}"
                )
            k = np.asarray(keys, dtype=float)
            if k.ndim != 2 or k.shape[1] != 2 or len(k) < 1:
                raise AnimationError(f"{where}: channel {name}: keys must be [[time, value], ...]")
            if np.any(np.diff(k[:, 0]) <= 0):
                raise AnimationError(f"{where}: channel {name}: key times must increase")
            channels[name] = Channel(k[:, 0].copy(), k[:, 1].copy(), interp)
        events = tuple(
            ClipEvent(float(e["time"]), str(e.get("type", "audio")), str(e.get("name", "")))
            for e in d.get("events") or []
        )
        last = max([c.times[-1] for c in channels.values()] + [e.time for e in events] + [0.0])
        duration = float(d.get("duration", last))
        mode = d.get("mode", "additive" if d.get("loop") else "absolute")
        if mode not in ("absolute", "additive"):
            raise AnimationError(f"{where}: mode must be 'absolute' or 'additive', not {mode!r}")
        if duration <= 0:
            raise AnimationError(f"{where}: a clip needs a positive duration")
        return cls(
            name=str(d.get("name", Path(source).stem if source else "clip")),
            channels=channels,
            duration=duration,
            mode=mode,
            loop=bool(d.get("loop", False)),
            blend_in=float(d.get("blend_in", 0.0 if d.get("loop") else 0.25)),
            blend_out=float(d.get("blend_out", 0.0 if d.get("loop") else 0.25)),
            events=events,
        )

    @classmethod
    def load(cls, path: str | Path) -> Clip:
        path = Path(path)
        return cls.from_dict(read_file(path), str(path))


def _smoothstep(x: float) -> float:
    return x * x * (3 - 2 * x)


def read_file(path: Path) -> dict:
    if not path.exists():
        raise AnimationError(f"{path}: no such file")
    text = path.read_text()
    data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    if not isinstance(data, dict):
        raise AnimationError(f"{path}: expected a mapping at the top level")
    return data


def load_library(directory: str | Path = ANIMATIONS_DIR) -> dict[str, Clip]:
    """Every clip (``*.yaml``, ``*.json``) in a directory, by name (shows live in ``shows/``)."""
    directory = Path(directory)
    clips = {}
    for path in sorted(list(directory.glob("*.yaml")) + list(directory.glob("*.json"))):
        clip = Clip.load(path)
        if clip.name in clips:
            raise AnimationError(f"{path}: a second clip named {clip.name!r}")
        clips[clip.name] = clip
    return clips


# ---------------------------------------------------------------------------------------------
# Joystick stage.


@dataclass
class JoystickState:
    """A gamepad's analog inputs, sticks in [-1, 1] (x right, y up), triggers in [0, 1]."""

    left_x: float = 0.0
    left_y: float = 0.0
    right_x: float = 0.0
    right_y: float = 0.0
    left_trigger: float = 0.0
    right_trigger: float = 0.0


def _span(x: float, at_minus: float, at_plus: float) -> float:
    """An axis value in [-1, 1] onto an offset: at_plus at +1, at_minus at -1, 0 at 0."""
    x = max(-1.0, min(1.0, float(x)))
    return x * at_plus if x >= 0 else -x * at_minus


@dataclass
class JoystickMapping:
    """How the sticks puppeteer Olaf (paper: standing -> gaze and posture; walking -> gaze and
    path velocity). Each entry is (offset at axis -1, offset at axis +1), added to the animated
    pose; rad, m, m/s, rad/s. The defaults stay inside the tasks' command ranges.

    Both modes: right stick = gaze (x: look left/right, y: look down/up).
    Standing: left stick x = torso yaw (turn left/right), y = torso pitch (lean back/forward);
      triggers (right - left) = torso height (lower/raise); torso roll is left to animation.
    Walking: left stick y = forward speed vx (back/forward), x = turning rate (left/right);
      triggers (right - left) = sidestep vy (left/right).
    """

    gaze_yaw: tuple[float, float] = (0.8, -0.8)
    gaze_pitch: tuple[float, float] = (0.3, -0.6)  # neck pitch > 0 looks down
    lean_yaw: tuple[float, float] = (0.3, -0.3)
    lean_pitch: tuple[float, float] = (-0.15, 0.2)
    height: tuple[float, float] = (-0.04, 0.015)
    vx: tuple[float, float] = (-0.2, 0.4)
    yaw_rate: tuple[float, float] = (0.8, -0.8)
    vy: tuple[float, float] = (0.15, -0.15)

    def offsets(self, js: JoystickState, mode: str) -> dict[str, float]:
        out = {
            "neck_yaw": _span(js.right_x, *self.gaze_yaw),
            "neck_pitch": _span(js.right_y, *self.gaze_pitch),
        }
        triggers = js.right_trigger - js.left_trigger
        if mode == "stand":
            out["torso_yaw"] = _span(js.left_x, *self.lean_yaw)
            out["torso_pitch"] = _span(js.left_y, *self.lean_pitch)
            out["torso_height"] = _span(triggers, *self.height)
        else:
            out["vx"] = _span(js.left_y, *self.vx)
            out["yaw_rate"] = _span(js.left_x, *self.yaw_rate)
            out["vy"] = _span(triggers, *self.vy)
        return out


# ---------------------------------------------------------------------------------------------
# The engine.


@dataclass
class EngineEvent:
    time: float  # s, show time
    type: str  # "audio", "clip_start", "clip_end", "policy_switch", ...
    name: str = ""
    detail: str = ""


@dataclass
class _Active:
    clip: Clip
    start: float


@dataclass
class AnimationEngine:
    """Background loops + triggered clips + joystick -> one pose over CHANNELS per tick."""

    library: dict[str, Clip]
    neutral: dict[str, float] = field(default_factory=dict)
    background: list[str] = field(default_factory=list)
    mapping: JoystickMapping = field(default_factory=JoystickMapping)

    def __post_init__(self) -> None:
        for name in self.background:
            self._clip(name)
        self.active: list[_Active] = []
        self._t_prev: float | None = None
        self.base = np.zeros(len(CHANNELS))
        for c, v in self.neutral.items():
            self.base[CHANNEL_INDEX[c]] = v

    def _clip(self, name: str) -> Clip:
        if name not in self.library:
            raise AnimationError(
                f"unknown clip {name!r}; available: {', '.join(sorted(self.library))}"
            )
        return self.library[name]

    def trigger(self, name: str, t: float) -> EngineEvent:
        clip = self._clip(name)
        if clip.loop:
            raise AnimationError(f"clip {name!r} is a background loop; add it to the background")
        self.active.append(_Active(clip, t))
        return EngineEvent(t, "clip_start", name)

    def set_background(self, names: list[str]) -> None:
        for n in names:
            self._clip(n)
        self.background = list(names)

    @property
    def busy(self) -> bool:
        return bool(self.active)

    def update(self, t: float, mode: str, joystick: JoystickState | None = None):
        """(pose (len(CHANNELS),), events in (t_prev, t]) at show time t for policy ``mode``."""
        pose = self.base.copy()
        events: list[EngineEvent] = []
        for name in self.background:  # stage 1
            for c, v in self.library[name].sample(t).items():
                pose[CHANNEL_INDEX[c]] += v
        t_prev = t if self._t_prev is None else self._t_prev
        still = []
        for a in self.active:  # stage 2, in the order triggered
            local, local_prev = t - a.start, t_prev - a.start
            w = a.clip.weight(local)
            for c, v in a.clip.sample(local).items():
                i = CHANNEL_INDEX[c]
                if a.clip.mode == "additive":
                    pose[i] += w * v
                else:  # absolute: the clip's value over the animated base of this channel
                    pose[i] = (1 - w) * pose[i] + w * (v + self._absolute_origin(c))
            for e in a.clip.events:
                if local_prev < e.time <= local or (e.time == 0 and local_prev < 0 <= local):
                    events.append(EngineEvent(a.start + e.time, e.type, e.name, a.clip.name))
            if local < a.clip.duration:
                still.append(a)
            else:
                events.append(EngineEvent(t, "clip_end", a.clip.name))
        self.active = still
        if joystick is not None:  # stage 3
            for c, v in self.mapping.offsets(joystick, mode).items():
                pose[CHANNEL_INDEX[c]] += v
        self._t_prev = t
        return pose, events

    def _absolute_origin(self, channel: str) -> float:
        """Absolute clips author posture channels as offsets from the neutral torso height
        (so a clip works whatever the neutral height is); every other channel is absolute."""
        return self.base[CHANNEL_INDEX[channel]] if channel == "torso_height" else 0.0


def command_from_pose(pose: np.ndarray, kind: str) -> np.ndarray:
    """g_t of a policy (its COMMAND_NAMES order) from the engine's pose."""
    return np.array([pose[CHANNEL_INDEX[c]] for c in COMMAND_NAMES[kind]])


def show_targets_from_pose(pose: np.ndarray) -> np.ndarray:
    """Functional show-function targets (SHOW_JOINTS order) from the engine's pose."""
    return pose[: len(SHOW)].copy()
