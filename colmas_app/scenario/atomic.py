"""Output files: checked before any work starts, written atomically, never over an input.

:func:`check_output_path` is called before a run (``colmas run -o``) so a bad path costs nothing: a
folder, a missing parent folder, a read-only place, a path that is one of the inputs. :func:`write_text_atomic`
writes a temporary file next to the destination, flushes it to disk and renames it over the destination,
so a reader sees the old file or the new one, never half of one; the temporary file is removed on every
exit path (an error, ``KeyboardInterrupt``, and ``SIGTERM``, which the CLI turns into ``SystemExit``).

Decisions: a new file gets the mode ``0o666 & ~umask`` (what ``open(path, "w")`` would give), a file
replaced keeps its mode; a symbolic link is written *through* (its target is replaced, the link stays);
a full disk or any other OS error becomes a :class:`~colmas_app.errors.ColmasError` naming the path.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Iterable
from pathlib import Path

from colmas_app.errors import ColmasError

__all__ = ["check_output_path", "write_text_atomic", "current_umask"]


def current_umask() -> int:
    """The process umask (read by setting it and restoring it at once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def check_output_path(path: str | os.PathLike[str], *, inputs: Iterable[str | os.PathLike[str]] = (),
                      option: str = "-o") -> Path:
    """The destination a writer will really replace (a symlink's target), or a ColmasError saying why
    ``path`` cannot be written: it is a folder, its folder is missing or read-only, or it is an input."""
    p = Path(path)
    where = f"{option} {p}"
    if str(p) == "" or p.name in ("", ".", ".."):
        raise ColmasError(f"{where}: give a file name, e.g. {option} solution.geojson")
    dest = Path(os.path.realpath(p))
    for src in inputs:
        if _same_file(p, Path(src)):
            raise ColmasError(f"{where}: this is the input file {src}; writing there would overwrite it: "
                              "choose another output name")
    if dest.is_dir():
        raise ColmasError(f"{where}: this is a folder; give a file name inside it, e.g. {option} {p / 'solution.geojson'}")
    folder = dest.parent
    if not folder.exists():
        raise ColmasError(f"{where}: the folder {folder} does not exist; create it or choose another path")
    if not folder.is_dir():
        raise ColmasError(f"{where}: {folder} is not a folder")
    if dest.exists() and not os.access(dest, os.W_OK):
        raise ColmasError(f"{where}: the file exists and is read-only; choose another path or make it writable")
    try:  # the only sure test (read-only mounts, ACLs, root): create the writer's temporary file, then remove it
        fd, probe = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ColmasError(f"{where}: cannot write in {folder}: {_reason(exc)}") from None
    return dest


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically: temporary file, fsync, rename over the destination."""
    dest = Path(os.path.realpath(path))
    try:
        mode = stat.S_IMODE(dest.stat().st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~current_umask()
    except OSError as exc:
        raise ColmasError(f"cannot write {path}: {exc.strerror or exc}") from None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    except OSError as exc:
        raise ColmasError(f"cannot write {path}: {_reason(exc)}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, dest)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise ColmasError(f"cannot write {path}: {_reason(exc)}; nothing was written") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _reason(exc: OSError) -> str:
    if exc.errno == errno.ENOSPC:
        return "the disk is full (free some space or write elsewhere)"
    if exc.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
        return f"{exc.strerror} (choose a writable place)"
    return exc.strerror or str(exc)
