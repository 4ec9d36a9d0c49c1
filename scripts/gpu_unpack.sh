#!/usr/bin/env bash
# Unpack what `scripts/gpu_session.sh train` returned (the device tool's files_at folder) into
# runs/: each run_<label>.tgz (label: the task, plus _<run_name> for an ablation), and its
# <label>_model_<n>.pt back into that run's directory, so
# `python play.py runs/<task>/<run>` and `python -m olaf.rl.ship` work, and the next GPU session
# can carry runs/<task>/<run>/ and continue it (RESUME=1 bash scripts/gpu_session.sh train ...).
#   bash scripts/gpu_unpack.sh FILES_AT
set -euo pipefail
src=${1:?usage: $0 FILES_AT}
for tgz in "$src"/run_*.tgz; do
  [ -e "$tgz" ] || { echo "no run_*.tgz in $src" >&2; exit 2; }
  task=$(basename "$tgz" .tgz); task=${task#run_}
  run=$(tar tzf "$tgz" | awk 'NR == 1')  # runs/<task>/<stamp>/ (awk reads it all: head would end tar with SIGPIPE, and pipefail this script)
  tar xzf "$tgz"
  for ckpt in "$src/${task}"_model_*.pt; do
    [ -e "$ckpt" ] && cp "$ckpt" "$run$(basename "$ckpt" | sed "s/^${task}_//")"
  done
  echo "$run: $(ls "$run" | grep -c '^model_') checkpoint(s)"
done
