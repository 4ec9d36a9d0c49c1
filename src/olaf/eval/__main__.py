"""``python -m olaf.eval <experiment> [checkpoint(s)] [options] [key=value ...]``

Experiments (each prints a table, writes JSON, saves runs/eval/eval_<experiment, - as _>.png):

  tracking        CKPT [CKPT ...]       joint-tracking error, falls, velocity, pushes
  thermal-fit     [LOG.csv] [--demo]    fit (alpha, beta, T_ambient); validate on a 10 min log
  thermal-reward  BASELINE THERMAL      neck temperature with and without the thermal reward
  impact          BASELINE IMPACT       foot velocity, touchdown speed, footfall sound (dB)
  heel-toe        FLAT HEEL_TOE         tracking and foot pitch, flat-foot vs heel-toe reference
  thermal-tradeoff [--discounts ...]    no policy: the level the discounted thermal reward implies

``key=value`` arguments override the task config stored in every checkpoint (as play.py).
``python -m olaf.eval <experiment> --help`` lists an experiment's options.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")

from olaf.config import ArgumentParser, ConfigError, parse_cli
from olaf.files import WriteError, as_write_error
from olaf.rl.checkpoint import CheckpointError

EXPERIMENTS = {  # name: (module, one line)
    "tracking": ("olaf.eval.tracking", "joint-tracking error, falls, velocity, pushes"),
    "thermal-fit": (
        "olaf.eval.thermal_fit_experiment",
        "fit (alpha, beta, T_ambient) from a log; --demo",
    ),
    "thermal-reward": ("olaf.eval.thermal_reward", "neck temperature with/without the reward"),
    "impact": ("olaf.eval.impact", "swing profiles, touchdown speed, footfall sound"),
    "heel-toe": ("olaf.eval.heel_toe", "flat-foot vs heel-toe: tracking, sole pitch"),
    "thermal-tradeoff": ("olaf.eval.thermal_tradeoff", "the level the thermal reward implies"),
}


def build_parser(experiment: str | None = None) -> argparse.ArgumentParser:
    """The command line. Only ``experiment``'s module is imported for its description and
    options: a policy experiment's module loads the environment, which the others, the list of
    experiments (``--help``) and a mistyped name need not wait for."""
    p = ArgumentParser(
        prog="python -m olaf.eval",
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="experiment", required=True, metavar="experiment")
    for name, (module, summary) in EXPERIMENTS.items():
        mod = importlib.import_module(module) if name == experiment else None
        sp = sub.add_parser(
            name,
            help=summary,
            description=None if mod is None else getattr(mod, "HELP", mod.__doc__ or "").strip(),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        if mod is not None:
            mod.add_arguments(sp)
        sp.add_argument("--json", help="result file (default runs/eval/<experiment, - as _>.json)")
        sp.add_argument(
            "--figure", help="figure file (default runs/eval/eval_<experiment, - as _>.png)"
        )
        sp.add_argument("--no-figure", action="store_true")
        if name not in ("thermal-fit", "thermal-tradeoff"):  # no policy is run
            sp.add_argument("--device", default="cpu", help="cpu (default), cuda:0 or auto")
            sp.add_argument("--seed", type=int, default=0)
        sp.set_defaults(module=module)
    return p


def chosen_experiment(positional: list[str]) -> str | None:
    """The experiment named on the command line: its first word that is not an option (the
    parser has no option of its own that takes a value)."""
    return next((a for a in positional if not a.startswith("-")), None)


def main(argv: list[str] | None = None) -> dict:
    argv = sys.argv[1:] if argv is None else list(argv)
    positional, overrides = parse_cli(argv)
    args = build_parser(chosen_experiment(positional)).parse_args(positional)
    args.overrides = overrides
    if overrides and args.experiment == "thermal-fit":
        raise ValueError(f"thermal-fit takes no key=value overrides: {overrides}")
    return importlib.import_module(args.module).run(args)


def cli() -> int:
    try:
        main()
    except (ConfigError, CheckpointError, ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (WriteError, OSError) as e:  # a full disk or a read-only folder
        if (fault := as_write_error(e)) is None:
            raise
        print(f"error: {fault}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(cli())
