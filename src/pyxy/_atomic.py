"""Atomic file writes: everything pyxy saves goes through :func:`write_atomic`.

Data flow::

    path --os.path.realpath--> target (a symlink is followed, as editors do)
         --> stale temporaries of the target removed (see below)
    bytes --> .TARGET.XXXXXXXX.tmp beside the target, locked while written
              (mode set at creation, flushed, fsynced)
          --os.replace--> target --> folder fsynced

    AtomicTemporary(path, suffix): the same steps for a writer that needs a
    file name (``cv2.VideoWriter``): .TARGET.XXXXXXXX.tmpSUFFIX is created,
    locked and given its mode here, the writer fills it by name, and
    ``commit()`` fsyncs and renames it (``discard()`` removes it)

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

__all__ = ["AtomicTemporary", "write_atomic"]

# mkstemp's alphabet: temporaries of earlier pyxy versions (made by mkstemp) match too.
_RANDOM = re.compile(r"[a-z0-9_]{8}")
_SUFFIX = re.compile(r"(\.[A-Za-z0-9]{1,10})?")
_TMP_END = re.compile(r"\.tmp(\.[A-Za-z0-9]{1,10})?")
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
    # ".tmp", then perhaps an extension (AtomicTemporary's suffix, for writers that choose a format by name)
    return (
        entry.startswith(prefix)
        and _RANDOM.fullmatch(entry[len(prefix) : len(prefix) + 8]) is not None
        and _TMP_END.fullmatch(entry[len(prefix) + 8 :]) is not None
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


def _create_temporary(folder: str, name: str, mode: int, suffix: str = "") -> tuple[int, str]:
    """Create, open and lock a new temporary for ``name`` in ``folder`` (its name ends ``.tmp`` + ``suffix``)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = os.path.join(folder, f".{name}.{secrets.token_hex(4)}.tmp{suffix}")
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


class AtomicTemporary:
    """A temporary file beside ``path`` for a writer that needs a file name, renamed onto ``path`` by :meth:`commit`.

    For writers that open the file themselves (``cv2.VideoWriter``): the
    temporary is created here, with the permissions :func:`write_atomic`
    gives (the old file's, or ``0666 & ~umask`` applied by the kernel; the
    process umask is never changed), and locked until it is renamed, so
    the next save of the same target removes it if this process is killed.
    Symlinks at ``path`` are followed as :func:`write_atomic` follows them.

    Parameters
    ----------
    path:
        The file to replace or create.
    suffix:
        End of the temporary's name after ``.tmp``: an extension such as
        ``".avi"`` (a dot and 1 to 10 letters or digits), which writers that
        choose a format by name need, or ``""``.

    Raises
    ------
    OSError
        The folder cannot be written, or ``path``'s symlinks loop.
    ValueError
        ``suffix`` is not ``""`` or an extension.
    """

    def __init__(self, path: str | os.PathLike[str], suffix: str = "") -> None:
        self._target = _resolve(os.fspath(path))
        self._folder, name = os.path.split(self._target)
        if not isinstance(suffix, str) or _SUFFIX.fullmatch(suffix) is None:
            raise ValueError(f"suffix must be '' or an extension such as '.avi', got {suffix!r}")
        _remove_stale(self._folder, name)
        try:
            mode: int | None = stat.S_IMODE(os.stat(self._target).st_mode)
        except FileNotFoundError:
            mode = None
        self._fd: int | None
        self._fd, self.path = _create_temporary(self._folder, name, 0o666 if mode is None else 0o600, suffix)
        self._mode = mode
        if mode is not None and hasattr(os, "fchmod"):
            os.fchmod(self._fd, mode)

    def commit(self) -> None:
        """Flush the temporary to disk and rename it onto the target (call once the writer has closed it)."""
        if self._fd is None:
            raise ValueError("this temporary was already committed or discarded")
        fd, self._fd = self._fd, None
        try:
            os.fsync(fd)  # the writer's data: fsync applies to the file, whichever descriptor wrote it
            if fcntl is not None:
                os.replace(self.path, self._target)  # still locked
        except BaseException:
            os.close(fd)
            with contextlib.suppress(OSError):
                os.unlink(self.path)
            raise
        os.close(fd)
        if fcntl is None:  # pragma: no cover - Windows renames closed files only
            if self._mode is not None:
                os.chmod(self.path, self._mode)
            os.replace(self.path, self._target)
        _fsync_folder(self._folder)

    def discard(self) -> None:
        """Remove the temporary; the target is left as it was (nothing if already committed)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(fd)
