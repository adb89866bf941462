"""Atomic file writes: everything pyxy saves goes through :func:`write_atomic`.

Data flow::

    path --os.path.realpath--> target (a symlink is followed, as editors do)
         --> stale temporaries of the target removed (see below)
    bytes --> .TARGET.XXXXXXXX.tmp beside the target, locked while written
              (mode set at creation, flushed, fsynced)
          --os.replace--> target --> folder fsynced

What holds:

- At the target there is always either the old file or the new one, whole,
  never a truncated mix: after a crash, a ``kill -9``, a full disk or a power
  loss (the file and then the folder are fsynced).
- A symlink stays a symlink: the file it points to is replaced, and the
  temporary file lives beside that file. A dangling link creates its target,
  as ``open(path, "w")`` would. A link loop is an :class:`OSError` (ELOOP).
- Permissions: the new file gets those of the file it replaces, or
  ``0666 & ~umask`` for a new file, the kernel applying the umask at
  creation. The process umask is never changed, not even for a moment, so
  other threads creating files meanwhile are not affected.
- Temporaries: a failed save removes its own. A save that is killed
  (``kill -9``, power loss) cannot, and leaves ``.TARGET.XXXXXXXX.tmp``; the
  next save of the same target removes every such file whose writer is gone.
  A live writer holds an exclusive ``flock`` on its temporary until it has
  renamed it, so a concurrent save (another thread or process) never
  removes it; the lock dies with its process, so a killed writer's file is
  free to go. Other names in the folder are never touched. On systems
  without ``fcntl.flock`` (Windows) nothing is cleaned up. Locks on network
  filesystems are only as good as the server's.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import stat

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = ["write_atomic"]

# mkstemp's alphabet: temporaries of earlier pyxy versions (made by mkstemp) match too.
_RANDOM = re.compile(r"[a-z0-9_]{8}")
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)


def _resolve(target: str) -> str:
    """``target`` with every symlink followed; ELOOP when the links go round."""
    resolved = os.path.realpath(target)
    if os.path.islink(resolved):  # realpath stops where the links loop
        raise OSError(errno.ELOOP, "Too many levels of symbolic links", target)
    return resolved


def _is_temporary_of(entry: str, name: str) -> bool:
    prefix = f".{name}."
    return (
        len(entry) == len(prefix) + 12
        and entry.startswith(prefix)
        and entry.endswith(".tmp")
        and _RANDOM.fullmatch(entry[len(prefix) : -4]) is not None
    )


def _locked_by_us(fd: int, path: str) -> bool:
    """Try an exclusive lock on ``fd``; True once held while ``path`` still names the same file."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    try:
        named = os.lstat(path)
    except OSError:
        return False
    held = os.fstat(fd)
    return (named.st_dev, named.st_ino) == (held.st_dev, held.st_ino)


def _remove_stale(folder: str, name: str) -> None:
    """Remove temporaries of ``name`` in ``folder`` that no live writer holds."""
    if fcntl is None:  # pragma: no cover - not POSIX
        return
    try:
        entries = [entry.name for entry in os.scandir(folder) if _is_temporary_of(entry.name, name)]
    except OSError:
        return
    for entry in entries:
        path = os.path.join(folder, entry)
        try:
            fd = os.open(path, os.O_RDONLY | _NOFOLLOW | _NONBLOCK | _CLOEXEC)
        except OSError:
            continue  # gone already, a symlink, or not ours to read
        try:
            # Locked and still at its name: no writer holds it, none can take it now.
            if stat.S_ISREG(os.fstat(fd).st_mode) and _locked_by_us(fd, path):
                os.unlink(path)
        except OSError:
            pass
        finally:
            os.close(fd)


def _create_temporary(folder: str, name: str, mode: int) -> tuple[int, str]:
    """Create, open and lock a new temporary for ``name`` in ``folder``."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = os.path.join(folder, f".{name}.{secrets.token_hex(4)}.tmp")
        try:
            fd = os.open(tmp, flags, mode)
        except FileExistsError:  # pragma: no cover - 2**32 names
            continue
        if fcntl is None or _locked_by_us(fd, tmp):  # pragma: no branch
            return fd, tmp
        # A cleaner took it between our open and our lock (and removes it): take another name.
        os.close(fd)  # pragma: no cover - a window of microseconds
    raise FileExistsError(errno.EEXIST, "no free temporary file name", os.path.join(folder, f".{name}.*.tmp"))


def _fsync_folder(folder: str) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY | _CLOEXEC)
    except OSError:  # pragma: no cover - Windows cannot open a folder
        return
    try:
        with contextlib.suppress(OSError):  # some filesystems refuse to fsync a folder
            os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (the module docstring says what holds).

    A symlink at ``path`` is followed: its target is replaced and the link
    stays. The new file keeps the permissions of the file it replaces, or
    gets ``0666 & ~umask`` when new. Temporaries that killed saves of the
    same target left behind are removed first.

    Raises
    ------
    OSError
        The folder cannot be written, ``path`` is a folder, or its symlinks
        loop; ``path`` is left untouched.
    TypeError
        ``data`` is not bytes-like; ``path`` is left untouched.
    """
    target = _resolve(os.fspath(path))
    folder, name = os.path.split(target)
    _remove_stale(folder, name)
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = None
    # A new file: 0666 with the umask applied by the kernel. Replacing one: private
    # (0600) until written, then exactly the old file's mode.
    fd, tmp = _create_temporary(folder, name, 0o666 if mode is None else 0o600)
    try:
        with os.fdopen(fd, "wb") as fh:
            if mode is not None and hasattr(os, "fchmod"):
                os.fchmod(fh.fileno(), mode)
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
            if fcntl is not None:
                os.replace(tmp, target)  # still locked: no cleaner can take it before the rename
        if fcntl is None:  # pragma: no cover - Windows renames closed files only
            if mode is not None:
                os.chmod(tmp, mode)
            os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_folder(folder)
