#!/usr/bin/env bash
# The first calls on a fresh, offline GPU host: each carries one .whl<N>/ folder of Warp's pieces
# (scripts/gpu_prepare.sh), and this keeps them in /root/stash, outside the repository copy that
# the next call replaces. The last folder, with the wheels, travels with the call that trains:
# scripts/gpu_env.sh puts the pieces together there.
#   carry [".whl"]:  bash scripts/gpu_stash.sh;  then [".whl2"], ... all but the last folder
set -euo pipefail
mkdir -p /root/stash
shopt -s nullglob
pieces=(.whl*/warp.tar.xz.part*)
[ ${#pieces[@]} -gt 0 ] || { echo "gpu_stash: no .whl*/warp.tar.xz.part* carried in this call" >&2; exit 2; }
cp "${pieces[@]}" /root/stash/
echo "gpu_stash: /root/stash has $(cd /root/stash && ls warp.tar.xz.part* | tr '\n' ' ')"
nvidia-smi -L || echo "gpu_stash: nvidia-smi failed (no GPU here?)"
