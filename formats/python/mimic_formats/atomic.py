"""Atomic file writes: a crash leaves the old file or the new one, never half."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_write_bytes", "atomic_write_text", "atomic_open"]


@contextlib.contextmanager
def atomic_open(path, mode: str = "wb") -> Iterator:
    """Open a temporary file beside ``path``; rename it over ``path`` on success.

    The temporary file lives in the target's folder so that the final
    ``os.replace`` is a rename within one file system (atomic on POSIX and
    Windows). If the body raises, the temporary file is removed and ``path``
    is left exactly as it was.

    Parameters
    ----------
    path : str or os.PathLike
        The target file.
    mode : {"wb", "w"}
        Binary or text (UTF-8, ``\\n`` line endings).

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> with atomic_open(os.path.join(d, "a.txt"), "w") as f:
    ...     _ = f.write("hello")
    >>> open(os.path.join(d, "a.txt")).read()
    'hello'
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_open: mode must be 'wb' or 'w', not {mode!r}")
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        # mkstemp makes the file 0600; give it the mode a plain open() would
        # (or the mode of the file it replaces).
        try:
            mode_bits = os.stat(target).st_mode & 0o7777
        except OSError:
            umask = os.umask(0)
            os.umask(umask)
            mode_bits = 0o666 & ~umask
        with contextlib.suppress(OSError, AttributeError):
            os.fchmod(fd, mode_bits)
        if mode == "w":
            f = os.fdopen(fd, "w", encoding="utf-8", newline="\n")
        else:
            f = os.fdopen(fd, "wb")
        with f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    # Sync the folder too, so that the rename itself survives a power cut.
    with contextlib.suppress(OSError, AttributeError):
        dfd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "x.bin")
    >>> atomic_write_bytes(p, b"MIMC")
    >>> open(p, "rb").read()
    b'MIMC'
    """
    with atomic_open(path, "wb") as f:
        f.write(data)


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` newlines) to ``path`` atomically.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "x.json")
    >>> atomic_write_text(p, "{}")
    >>> open(p).read()
    '{}'
    """
    with atomic_open(path, "w") as f:
        f.write(text)
