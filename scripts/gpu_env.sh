# Source on an offline GPU host (see ../shared/gpu/README.md): installs the carried MuJoCo-Warp,
# Warp and rsl-rl wheels into /tmp/site once, then sets the environment for this shell.
#   first calls (carry .whl, then .whl2, ...: all wheel folders but the last): bash scripts/gpu_stash.sh
#   then (carry the last folder, the reference cache and .wpcache): source scripts/gpu_env.sh && ...
S=/tmp/site
if [ ! -f "$S/.olaf_ready" ]; then
  # the last wheel folder (the one with the wheels) names Warp's pieces; the others were stashed
  last=$(ls -d .whl*/ 2>/dev/null | while read -r d; do [ -f "$d/warp.tar.xz.sha256" ] && echo "${d%/}"; done | tail -1)
  if [ -z "$last" ]; then
    echo "gpu_env: carry the last wheel folder (the one with warp.tar.xz.sha256) in this call" >&2
    return 3 2>/dev/null || exit 3
  fi
  mkdir -p "$S"
  pieces=()
  # a folder made before the list existed: every piece carried here or stashed, in order
  for name in $(cat "$last/warp.tar.xz.parts" 2>/dev/null \
                || ls "$last" /root/stash 2>/dev/null | grep '^warp\.tar\.xz\.part' | sort -u); do
    if [ -f "$last/$name" ]; then pieces+=("$last/$name")
    elif [ -f "/root/stash/$name" ]; then pieces+=("/root/stash/$name")
    else
      echo "gpu_env: $name is not stashed on this host (a fresh host, or a call missed): run the stash calls again" >&2
      return 3 2>/dev/null || exit 3
    fi
  done
  if ! { cat "${pieces[@]}" > /tmp/w.txz \
         && echo "$(cat "$last/warp.tar.xz.sha256")  /tmp/w.txz" | sha256sum -c --quiet \
         && xz -dc -T0 /tmp/w.txz | tar -x -C "$S"; }; then
    echo "gpu_env: Warp's pieces do not add up (checksum): stash them again" >&2
    return 3 2>/dev/null || exit 3
  fi
  python3 -m pip install -q --no-index --no-deps --no-compile --target "$S" "$last"/*.whl \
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
