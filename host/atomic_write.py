"""Write a file whole or not at all, with the mode any new file gets (0o666 less the umask).

The bytes go to a temporary ``.<name>.<random>.tmp`` in the same folder (created with mode
0o666, so the kernel applies the umask, as for ``open(path, "w")``), are flushed to disk, then
renamed over ``path``.  On any failure the temporary file is removed: ``path`` keeps its old
content, or does not exist.  An error names what the caller gave, never the temporary file: a
missing folder (``sp: no such folder (for sp/paper)``), or ``path`` when the rename fails.
"""

from __future__ import annotations

import errno
import os
import secrets
from pathlib import Path

__all__ = ["write_atomic"]


def write_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see the module docstring); returns ``path``."""
    path = Path(path)
    folder = path.parent
    while True:
        tmp = folder / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
        except OSError as exc:
            raise _folder_error(exc, folder, path) from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        try:
            os.replace(tmp, path)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, str(path)) from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _sync_folder(folder)
    return path


def _folder_error(exc: OSError, folder: Path, path: Path) -> OSError:
    """The error of creating the temporary file in ``folder``, naming the folder."""
    reasons = {errno.ENOENT: "no such folder", errno.ENOTDIR: "not a folder"}
    reason = reasons.get(exc.errno, exc.strerror)
    return OSError(exc.errno, f"{reason} (for {path})", str(folder))


def _sync_folder(folder: Path) -> None:
    """Make the rename durable (POSIX); a platform without directory fsync skips it."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
