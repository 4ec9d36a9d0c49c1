"""``python -m olaf.runtime [POLICY ...] [--show NAME|FILE] [--rerun OUT.rrd]``: run a show.

``--show keyboard`` puppeteers Olaf from the terminal instead, in real time (the keys are
printed at the start; x stops).

POLICY: exported policy files (``policy.onnx`` or TorchScript ``policy.pt`` from olaf.rl.export,
or a directory holding them); the task in each file's metadata says whether it stands or walks.
Without POLICY the shipped ONNX policies in ``policies/`` run, where there are any.
A kind without a file runs on the PD-on-reference stand-in, which only holds Olaf up standing
(add ``--harness`` to exercise walking shows with it: torso springs, as on a gantry).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from olaf.config import ArgumentParser, ConfigError, positive
from olaf.runtime.joystick import KEY_HELP, IdleSource, KeyboardSource, ShowScript, TerminalKeys
from olaf.runtime.loop import Runtime, RuntimeOptions
from olaf.runtime.policy import Policy, PolicyError, shipped_onnx
from olaf.runtime.records import walked_distance
from olaf.runtime.rerun_log import write_rerun
from olaf.viz import recording_path


def _policy_files(paths: list[str]) -> list[Path]:
    out = []
    for p in map(Path, paths):
        if p.is_dir():
            # ONNX where onnxruntime is installed, else the TorchScript twin of the export
            onnx = sorted(p.glob("*.onnx")) if importlib.util.find_spec("onnxruntime") else []
            found = onnx or sorted(p.glob("*.pt"))
            if not found:
                raise PolicyError(f"{p}: no policy.onnx or policy.pt inside")
            out += found
        else:
            out.append(p)
    return out


def main(argv=None) -> int:
    ap = ArgumentParser(prog="python -m olaf.runtime", description=__doc__.split("\n")[0])
    ap.add_argument("policies", nargs="*", help="exported policy files or folders")
    ap.add_argument(
        "--show",
        default="demo",
        help="show name (robots/olaf/animations/shows) or file; 'idle': stand only; "
        "'keyboard': puppeteer from the terminal",
    )
    ap.add_argument("--duration", type=positive, default=None, help="s (default: the show's)")
    ap.add_argument("--rerun", default=None, metavar="OUT.rrd", help="write a rerun recording")
    ap.add_argument("--spawn", action="store_true", help="open the rerun viewer")
    ap.add_argument("--realtime", action="store_true", help="pace the loop to the wall clock")
    ap.add_argument("--harness", action="store_true", help="torso springs (stand-in walking only)")
    ap.add_argument("--no-costume", action="store_true", help="no costume torque on the jaw")
    ap.add_argument("--no-feedforward", action="store_true", help="jaw PD without tau_ff")
    args = ap.parse_args(argv)

    try:
        policies = {}
        for f in _policy_files(args.policies) if args.policies else shipped_onnx():
            p = Policy.load(f)
            if p.kind in policies:
                raise PolicyError(f"{f}: a second {p.kind} policy")
            policies[p.kind] = p
        idle_loops = ["breathing", "eye_idle", "arm_idle", "neck_idle"]
        source: IdleSource | KeyboardSource | ShowScript
        if args.show == "idle":
            source = IdleSource(duration=args.duration or 10.0, background=idle_loops)
        elif args.show == "keyboard":
            if not sys.stdin.isatty():
                raise ValueError("--show keyboard reads the terminal: run it in one")
            source = KeyboardSource(background=idle_loops)  # its clips: the runtime's library
            args.realtime = True  # a person's keys arrive in wall-clock time
        else:
            source = ShowScript.load(args.show)
        options = RuntimeOptions(
            realtime=args.realtime,
            harness=args.harness,
            costume=not args.no_costume,
            jaw_feedforward=not args.no_feedforward,
        )
        rt = Runtime(policies, source=source, options=options)
    except (PolicyError, ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for kind in rt.stand_ins:
        print(
            f"note: no {kind} policy given: the PD-on-reference stand-in drives it "
            "(not a learned policy; it does not balance a walk)",
            file=sys.stderr,
        )
    walks = isinstance(source, KeyboardSource) or any(
        c.action == "walk" for c in getattr(source, "timeline", [])
    )  # a person at the keyboard may walk
    if "walk" in rt.stand_ins and walks and not args.harness:
        print(
            "note: this show walks on the stand-in without --harness: expect a fall",
            file=sys.stderr,
        )
    print(f"show {source.name!r}: {len(rt.library)} clips, background {rt.engine.background}")
    if isinstance(source, KeyboardSource):
        source.clips = [c for c in sorted(rt.library) if c not in idle_loops]
        print(KEY_HELP)
        print("clips: " + ", ".join(f"{i + 1} {c}" for i, c in enumerate(source.clips)))
        with TerminalKeys() as keys:
            source.keys = keys
            s = rt.run(args.duration)
    else:
        s = rt.run(args.duration)
    for ev in s.events:
        print(f"  {ev.time:7.2f} s  {ev.type:16s} {ev.name} {ev.detail}".rstrip())
    commanded, travelled = walked_distance(rt.log)
    if commanded > 0:
        print(
            f"walking: {commanded:.2f} m of path commanded, the torso travelled {travelled:.2f} m",
            flush=True,
        )
    print(
        f"ran {s.sim_seconds:.2f} s of show in {s.wall_seconds:.2f} s wall: real-time factor "
        f"{s.real_time_factor:.2f}; switches {len(s.switches)}; "
        f"{'FELL' if s.fell else 'no fall'}{'; harness on' if args.harness else ''}"
    )
    if args.rerun or args.spawn:
        # with --spawn alone the recording still goes to a file: a viewer may not open
        try:
            out = recording_path(args.rerun, Path("runs/runtime") / f"{source.name}.rrd", "--rerun")
        except ConfigError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        problem = write_rerun(rt, out, spawn=args.spawn)
        if problem:
            print(f"note: {problem}", file=sys.stderr)
        print(f"rerun recording: {out} (view: rerun {out})")
    return 1 if s.fell else 0


if __name__ == "__main__":
    raise SystemExit(main())
