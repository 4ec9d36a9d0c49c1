"""Writing outputs whole or not at all: a temporary name beside the target, renamed onto it when
complete, removed when anything fails (a full disk, a read-only folder, Ctrl-C), so that a
checkpoint, an export or a result file is never left half-written under its real name."""

from __future__ import annotations

import contextlib
import errno
import os
from collections.abc import Iterator
from pathlib import Path


class WriteError(RuntimeError):
    """An output could not be written; the message is one line naming the file and the reason."""


# What a full disk or a folder one may not write looks like, from whichever writer met it (our
# atomic writes, TensorBoard's event file, a log): reported as one line by the commands.
WRITE_FAULTS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM}


def as_write_error(e: BaseException) -> WriteError | None:
    """``e`` as a ``WriteError``: itself if it is one, one made for an ``OSError`` that is a write
    fault, else None (a real bug, to be raised as it is)."""
    if isinstance(e, WriteError):
        return e
    if not isinstance(e, OSError) or e.errno not in WRITE_FAULTS:
        return None
    where = f"{e.filename}" if e.filename else "an output file"
    return WriteError(f"cannot write {where} ({reason(e)})")


def reason(e: BaseException) -> str:
    if isinstance(e, OSError) and e.strerror:
        return e.strerror
    return " ".join(str(e).split())[:120] or type(e).__name__


@contextlib.contextmanager
def atomic_path(path: str | Path, runtime_errors: bool = False) -> Iterator[Path]:
    """Yield a temporary path to write ``path``'s content to; on success it replaces ``path``.

    An ``OSError`` inside the block (and a ``RuntimeError`` with ``runtime_errors``, which is how
    torch's serializers report a short write) becomes a ``WriteError``; the temporary file is
    removed whatever happened, and an existing ``path`` is left as it was.
    """
    path = Path(path)
    # the suffix kept (savers that append theirs see it); the pid keeps concurrent writers apart
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp{path.suffix}")
    caught = (OSError, RuntimeError) if runtime_errors else (OSError,)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        yield tmp
        os.replace(tmp, path)
    except caught as e:
        tmp.unlink(missing_ok=True)
        if isinstance(e, WriteError):
            raise
        raise WriteError(f"cannot write {path} ({reason(e)})") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """``Path.write_text``, whole or not at all."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def make_dir(path: str | Path, exist_ok: bool = True) -> Path:
    """``mkdir -p``, with a failure as one line."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=exist_ok)
    except FileExistsError:
        raise
    except OSError as e:
        raise WriteError(f"cannot make folder {path} ({reason(e)})") from None
    return path


def unique_path(path: str | Path) -> Path:
    """``path``, or ``<stem>_1<suffix>``, ``_2``, ... where it exists: a default output name that
    never overwrites an earlier run's file."""
    path = Path(path)
    candidate, n = path, 1
    while candidate.exists():
        candidate = path.with_name(f"{path.stem}_{n}{path.suffix}")
        n += 1
    return candidate
