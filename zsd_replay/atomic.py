"""Write a file so that its final name only ever holds a complete file.

The content goes to a temporary name in the same folder (a rename is atomic only within one
file system), is flushed and fsynced, and is renamed over the final name on success; on any
failure, or a kill, the temporary file is what is left (removed on failure), and the final
name keeps what it held before.

Some final names are not a file to replace. A device or a FIFO (``/dev/null``, a named
pipe, a terminal) is written into as it is: there is nothing to keep whole, and replacing it
with a file broke the device for the whole machine. So is this process's own stdout or
stderr (``--jsonl /dev/stdout``) whatever it is redirected to, through its descriptor: a
log appended to (``>>``) is appended to, never truncated or replaced. A symbolic link is
followed: the file it points to is written (atomically), and the link stays; one that
points at a file not there yet makes that file, when its folder exists. A link whose
target's folder is not there, or a loop of links, is refused (``OutputError``) and left as
it is: no folder is made through a link, and a link is never replaced by a file.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any, BinaryIO, TextIO, cast

from zsd_replay.errors import OutputError, ZsdError

__all__ = [
    "TMP_SUFFIX",
    "WRITE_ERRNOS",
    "atomic_binary",
    "atomic_path",
    "atomic_text",
    "fsync_dir",
    "stream_mode",
    "write_bytes",
    "write_text",
]

TMP_SUFFIX = ".tmp"
"""Suffix of the temporary names (``.NAME.XXXXXXXX.tmp``): a leftover one is a killed run.

Not the final suffix, so that a glob for ``*.mcap`` or ``*.tsv`` never picks one up.
"""


def fsync_dir(directory: Path) -> None:
    """Flush a folder's entries to disk, so a rename or a new file survives a power cut."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return  # some file systems (and platforms) cannot open a folder: nothing to do
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG})
"""Errors only writing gives (a full or read-only disk): said in one line naming the file."""


def _cannot_write(err: OSError, path: Path) -> ZsdError:
    """The one line of ``err`` writing ``path``: an ``OutputError`` for a full disk."""
    kind = OutputError if err.errno in WRITE_ERRNOS else ZsdError
    return kind(f"{path}: cannot write: {err.strerror or err}")


def _said(err: BaseException, path: Path) -> BaseException:
    """``err``, or an ``OutputError`` naming ``path`` when writing it hit a full disk."""
    if isinstance(err, OSError) and err.errno in WRITE_ERRNOS:
        return _cannot_write(err, path)
    return err


def _std_stream(path: Path) -> int | None:
    """1 or 2 when ``path`` is this process's stdout or stderr (``/dev/stdout``), else None."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    for fd in (1, 2):
        with contextlib.suppress(OSError):
            if os.path.samestat(st, os.fstat(fd)):
                return fd
    return None


def stream_mode(path: Path) -> int:
    """The file type (``stat.S_IFMT``) of a device, FIFO or socket at ``path``, else 0.

    Through a link too; 0 for a file, a folder, or nothing there. Such a name is written
    into as it is, never replaced.
    """
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return 0  # not there yet, or a dangling link
    return 0 if stat.S_ISREG(mode) or stat.S_ISDIR(mode) else stat.S_IFMT(mode)


def _target(path: Path) -> tuple[Path, bool]:
    """Where to write for the final name ``path``, and whether it is a device or FIFO.

    A symlink is followed to the file it names (the link is kept); a device, FIFO or socket
    (through a link too) is written into directly. A link that names no place for a file
    raises ``OutputError``: writing beside it would replace the link.
    """
    if stream_mode(path):
        return path, True
    if path.is_symlink():
        target = Path(os.path.realpath(path))
        if target.is_symlink():  # realpath stops at the link where it found a loop
            raise OutputError(f"{path}: cannot write: a loop of symbolic links (left as it is)")
        folder = target.parent
        if not (target.exists() or folder.is_dir()):
            what = "is not a folder" if folder.exists() else "does not exist"
            raise OutputError(
                f"{path}: cannot write: a link to {str(target)!r}, whose folder "
                f"{str(folder)!r} {what} (the link is left as it is: make the folder, or "
                "give another name)"
            )
        return target, False
    return path, False


def _temp_name(path: Path) -> Path:
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent)
    os.close(fd)
    return Path(name)


def _commit(tmp: Path, path: Path) -> None:
    # mkstemp makes the file 0600; give it the mode a plain open() would have.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)
    fsync_dir(path.parent)


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` for a writer that takes a path (rerun, pyarrow).

    On success it is fsynced and renamed to ``path``; on an exception it is removed.
    """
    path = Path(path)
    if path.is_dir():
        raise ZsdError(f"{path}: is a directory")
    path, special = _target(path)
    if special or _std_stream(path) is not None:
        yield path
        return
    try:
        tmp = _temp_name(path)
    except OSError as err:
        raise _cannot_write(err, path) from err
    try:
        yield tmp
        with tmp.open("rb+") as stream:
            os.fsync(stream.fileno())
        _commit(tmp, path)
    except BaseException as err:
        tmp.unlink(missing_ok=True)
        said = _said(err, path)
        if said is err:
            raise
        raise said from err


@contextlib.contextmanager
def _atomic_stream(path: Path, text: bool) -> Iterator[IO[Any]]:
    path = Path(path)
    if path.is_dir():
        raise ZsdError(f"{path}: is a directory")
    std = _std_stream(path)
    path, special = _target(path)
    if special or std is not None:
        # Our own stdout or stderr through its descriptor: a redirect's file is written
        # where it stands (appended to with >>), not truncated by opening it again.
        text_args: dict[str, Any] = {"encoding": "utf-8", "newline": ""} if text else {}
        mode = "w" if text else "wb"
        try:
            direct: IO[Any] = (
                os.fdopen(os.dup(std), mode, **text_args)
                if std is not None
                else path.open(mode, **text_args)
            )
        except OSError as err:
            raise _cannot_write(err, path) from err
        with direct:
            yield direct
        return
    try:
        tmp = _temp_name(path)
    except FileNotFoundError as err:
        raise ZsdError(f"{path}: cannot write: no such folder {str(path.parent)!r}") from err
    except OSError as err:
        raise _cannot_write(err, path) from err
    try:
        stream: IO[Any] = tmp.open("w", encoding="utf-8", newline="") if text else tmp.open("wb")
        with stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        _commit(tmp, path)
    except BaseException as err:
        tmp.unlink(missing_ok=True)
        said = _said(err, path)
        if said is err:
            raise
        raise said from err


def atomic_binary(path: Path) -> contextlib.AbstractContextManager[BinaryIO]:
    """Open a temporary file beside ``path`` for binary writing; rename it to ``path`` on success.

    Raises ``ZsdError`` naming ``path`` when it cannot be written.
    """
    return cast(contextlib.AbstractContextManager[BinaryIO], _atomic_stream(path, False))


def atomic_text(path: Path) -> contextlib.AbstractContextManager[TextIO]:
    """Like ``atomic_binary``, for UTF-8 text (newlines written as given)."""
    return cast(contextlib.AbstractContextManager[TextIO], _atomic_stream(path, True))


def write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_binary(path) as stream:
        stream.write(data)


def write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_text(path) as stream:
        stream.write(text)
