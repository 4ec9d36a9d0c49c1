"""Warp's console messages, off unless ``OLAF_WARP_VERBOSE=1``: Warp announces every kernel module
it loads (hundreds for MuJoCo-Warp), and a user should see this project's progress output, not
those. Imported by the modules that define or load Warp kernels, before any module loads."""

import os

import warp as wp

VERBOSE = os.environ.get("OLAF_WARP_VERBOSE", "0") == "1"
if not VERBOSE:
    wp.config.log_level = wp.LOG_WARNING
