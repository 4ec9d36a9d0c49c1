#!/usr/bin/env bash
# Everything a lent, offline GPU host needs that only this machine can make (all git-ignored, so
# a fresh checkout lacks it): about 8 minutes on 2 cores, best started first thing in a session.
#   bash scripts/gpu_prepare.sh
# Writes .whl/, .whl2/, .whl3/ (MuJoCo-Warp and Warp, by the development environment's
# shared/gpu/prepare-wheels.sh, in pieces of CHUNK_MIB (40) MiB, the pure-Python wheels training
# needs there, at the versions installed here, in the last folder), and .wpcache/wpcache.txz with
# the reference library (scripts/gpu_kernel_cache.py). Pieces of 40 MiB, not the 59 the script
# defaults to, leave every call room for the repository (which travels with each call: shipped
# policies included) and the last one room for the runs, the references and the kernel cache.
# Then: the calls of scripts/gpu_stash.sh and gpu_env.sh (docs/training.md, "On an offline GPU host").
set -euo pipefail
cd "$(dirname "$0")/.."
SHARED=${SHARED:-../shared}
[ -x "$SHARED/gpu/prepare-wheels.sh" ] || { echo "gpu_prepare: no $SHARED/gpu/prepare-wheels.sh (set SHARED)" >&2; exit 2; }
python3 -c "import olaf, rsl_rl, mujoco_warp" 2>/dev/null \
  || { echo "gpu_prepare: install the project first: pip install -e \".[test]\"" >&2; exit 2; }
CHUNK_MIB=${CHUNK_MIB:-40} "$SHARED/gpu/prepare-wheels.sh" . | tail -3
last=$(ls -d .whl .whl[0-9]* | sort -V | tail -1)
# the pieces in order, so the host can tell a missed stash call from a finished one
ls .whl*/warp.tar.xz.part* | xargs -n1 basename | sort > "$last/warp.tar.xz.parts"
# what the host lacks (torch, numpy, pyyaml, onnx, tensorboard are there), pinned to this machine's
pins=$(python3 - <<'PY'
from importlib.metadata import version
names = ["rsl-rl-lib", "tensordict", "pyvers", "GitPython", "gitdb", "smmap", "onnxscript",
         "onnx-ir", "gymnasium", "Farama-Notifications"]
print(" ".join(f"{n}=={version(n)}" for n in names))
PY
)
# shellcheck disable=SC2086  # one argument per pin
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_17_x86_64 -d "$last" $pins 2>&1 \
  | grep -v "is ignored" || true
echo "gpu_prepare: $last has $(ls "$last"/*.whl | wc -l) wheels ($pins)"
GIT_PYTHON_REFRESH=quiet python3 scripts/gpu_kernel_cache.py 2>&1 | grep "^\[kernel cache\]" | tail -2
du -sh .whl* .wpcache robots/olaf/cache
echo "gpu_prepare: device calls: carry each of $(ls -d .whl* | sort -V | head -n -1 | tr '\n' ' ')with"\
  "'bash scripts/gpu_stash.sh', then $last with the training call"
