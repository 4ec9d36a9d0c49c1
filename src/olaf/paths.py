"""Where the data folders are.

In a source checkout (``pip install -e .``) the tasks, reward sets, robot files and shipped
policies are the repository's top-level ``envs/``, ``rewards/``, ``robots/`` and ``policies/``;
an installed wheel carries copies of them inside the package (``olaf/envs``, ...; see
``pyproject.toml``). ``OLAF_ROOT`` points at another folder that has them; ``OLAF_CACHE`` moves the
reference library's cache (default: ``robots/olaf/cache`` in a checkout, else
``~/.cache/olaf``, as an installed package's folder may not be writable).
"""

import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = _PACKAGE.parents[1]  # src/olaf -> the repository, when this is one


def _root() -> tuple[Path, Path | None]:
    """(the folder holding envs/, rewards/, robots/, policies/; the source tree, if any)."""
    if "OLAF_ROOT" in os.environ:
        root = Path(os.environ["OLAF_ROOT"])
        return root, root if (root / ".git").exists() else None
    if (_CHECKOUT / "envs").is_dir() and (_CHECKOUT / "src" / "olaf").is_dir():
        return _CHECKOUT, _CHECKOUT
    return _PACKAGE, None  # an installed wheel: the folders are package data


REPO_ROOT, SOURCE_TREE = _root()
ENVS_DIR = REPO_ROOT / "envs"
REWARDS_DIR = REPO_ROOT / "rewards"
ROBOTS_DIR = REPO_ROOT / "robots"
POLICY_DIR = REPO_ROOT / "policies"  # trained policies shipped with the code (olaf.rl.ship)
_DEFAULT_CACHE = (
    ROBOTS_DIR / "olaf" / "cache"
    if SOURCE_TREE is not None or "OLAF_ROOT" in os.environ
    else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "olaf"
)
CACHE_DIR = Path(os.environ.get("OLAF_CACHE", _DEFAULT_CACHE))
