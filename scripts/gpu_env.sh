# Source on an offline GPU host (see ../shared/gpu/README.md): installs the carried MuJoCo-Warp,
# Warp and rsl-rl wheels into /tmp/site once, then sets the environment for this shell.
#   step 1 (carry .whl):  mkdir -p /root/stash && cp .whl/warp.tar.xz.part00 /root/stash/
#   step 2 (carry .whl2, the reference cache and .wpcache): source scripts/gpu_env.sh && ...
S=/tmp/site
if [ ! -f "$S/.olaf_ready" ]; then
  mkdir -p "$S"
  if ! { cat /root/stash/warp.tar.xz.part* .whl2/warp.tar.xz.part* > /tmp/w.txz \
         && echo "$(cat .whl2/warp.tar.xz.sha256)  /tmp/w.txz" | sha256sum -c --quiet \
         && xz -dc -T0 /tmp/w.txz | tar -x -C "$S"; }; then
    echo "gpu_env: the first warp piece is not stashed on this host: run step 1 again" >&2
    return 3 2>/dev/null || exit 3
  fi
  python3 -m pip install -q --no-index --no-deps --no-compile --target "$S" .whl2/*.whl \
    || { echo "gpu_env: wheel install failed" >&2; return 4 2>/dev/null || exit 4; }
  touch "$S/.olaf_ready"
fi
# Warp kernels compiled here ahead of time (python scripts/gpu_kernel_cache.py; carried as .wpcache):
# saves the first compile (about a minute of device time); a module they miss compiles as usual
if [ -f .wpcache/wpcache.txz ] && [ ! -f /tmp/wpcache/.olaf_unpacked ]; then
  mkdir -p /tmp/wpcache && tar -xJf .wpcache/wpcache.txz -C /tmp/wpcache \
    && touch /tmp/wpcache/.olaf_unpacked && echo "gpu_env: Warp kernel cache unpacked" >&2
fi
export PYTHONPATH="$S:$PWD/src" WARP_CACHE_PATH=/tmp/wpcache PYTHONUNBUFFERED=1 GIT_PYTHON_REFRESH=quiet
