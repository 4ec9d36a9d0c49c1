"""Where the repository's data folders are."""

import os
from pathlib import Path

REPO_ROOT = Path(os.environ.get("OLAF_ROOT", Path(__file__).resolve().parents[2]))
ENVS_DIR = REPO_ROOT / "envs"
REWARDS_DIR = REPO_ROOT / "rewards"
ROBOTS_DIR = REPO_ROOT / "robots"
POLICY_DIR = REPO_ROOT / "policies"  # trained policies shipped with the code (olaf.rl.ship)
CACHE_DIR = Path(os.environ.get("OLAF_CACHE", REPO_ROOT / "robots" / "olaf" / "cache"))


def unique_path(path: Path) -> Path:
    """``path``, or ``<stem>_1<suffix>``, ``_2``, ... where it exists: a default output name that
    never overwrites an earlier run's file."""
    path = Path(path)
    candidate, n = path, 1
    while candidate.exists():
        candidate = path.with_name(f"{path.stem}_{n}{path.suffix}")
        n += 1
    return candidate
