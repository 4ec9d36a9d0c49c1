#!/usr/bin/env bash
# docs/results.md, "Smoke test (NOT results)": every policy experiment of `python -m olaf.eval`
# end to end on policies trained for one iteration (32 x 32 networks, 2 worlds), printing each
# command, its wall time and its table. They fall within seconds: this shows the pipeline and
# what it prints, nothing about the method.
#   bash scripts/eval_smoke.sh [WORKDIR]      (about 5 min on 2 free cores)
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-$(mktemp -d)}
mkdir -p "$work"
export GIT_PYTHON_REFRESH=quiet
tiny=(runner.max_iterations=1 sim.num_envs_cpu=2 "actor.hidden_dims=[32,32]"
      "critic.hidden_dims=[32,32]" seed=0 log_root="$work/runs")

train() {  # train <name> task=... [overrides]; prints the checkpoint
  python3 train.py "${@:2}" "${tiny[@]}" run_name="$1" > "$work/train_$1.log" 2>&1 \
    || { tail -20 "$work/train_$1.log" >&2; exit 1; }
  ls -d "$work"/runs/*/*_"$1"/model_1.pt
}
STAND=$(train stand task=olaf_stand)
STAND_NO_THERMAL=$(train stand_no_thermal task=olaf_stand rewards.neck_temperature.weight=0)
WALK=$(train walk task=olaf_walk)
WALK_FLAT=$(train walk_flat task=olaf_walk_flat)

experiment() {  # experiment "<label args>" <real args...>: the table, under its command and time
  local shown=$1; shift
  local t0=$SECONDS
  python3 -m olaf.eval "$@" --json "$work/$1.json" --figure "$work/$1.png" > "$work/eval.log" 2>&1 \
    || { tail -20 "$work/eval.log" >&2; exit 1; }
  echo "python -m olaf.eval $shown   ($((SECONDS - t0)) s)"
  grep -E '^\|' "$work/eval.log"
  echo
}
experiment "tracking STAND WALK --minutes 0.5 --worlds 4 --push-minutes 0.5" \
  tracking "$STAND" "$WALK" --minutes 0.5 --worlds 4 --push-minutes 0.5
experiment "thermal-reward STAND_NO_THERMAL STAND --seconds 30 --minutes 1 --worlds 2" \
  thermal-reward "$STAND_NO_THERMAL" "$STAND" --seconds 30 --minutes 1 --worlds 2
experiment "impact WALK WALK --seconds 20 --worlds 4" impact "$WALK" "$WALK" --seconds 20 --worlds 4
experiment "heel-toe WALK_FLAT WALK --seconds 20 --worlds 4" \
  heel-toe "$WALK_FLAT" "$WALK" --seconds 20 --worlds 4
echo "eval_smoke: files in $work"
