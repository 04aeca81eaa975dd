"""Where CAN frames come from: a live python-can bus or a CAN log file."""

from __future__ import annotations

import contextlib
import gc
import importlib.util
import io
import logging
import os
import pathlib
import struct
import sys
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol, TextIO, runtime_checkable

import can
from can.io.blf import FILE_HEADER_STRUCT, BLFParseError

from zsd_replay.errors import CanError, CanUnavailableError
from zsd_replay.vehicle.frame_check import frame_problem

__all__ = [
    "LOG_FORMATS",
    "MDF_INSTALL",
    "CanFrameSource",
    "SkippedFrames",
    "check_interface",
    "open_bus",
    "read_log",
]

#: Log suffixes read through ``can.LogReader``, with the format each one names.
LOG_FORMATS: dict[str, str] = {
    ".asc": "Vector ASC",
    ".blf": "Vector BLF",
    ".log": "candump -L",
    ".trc": "PEAK TRC",
    ".csv": "python-can CSV",
    ".mf4": "ASAM MDF4",
}

#: The install line that brings what python-can needs to read ASAM MDF4 logs.
MDF_INSTALL = "pip install 'zsd-replay[mdf]' (or asammdf)"

# What python-can's readers raise on a damaged or foreign file (BLF: BLFParseError,
# struct.error, zlib.error; TRC: NotImplementedError for versions it cannot read).
_READ_ERRORS = (
    OSError,
    ValueError,
    IndexError,
    KeyError,
    NotImplementedError,
    struct.error,
    zlib.error,
    BLFParseError,
    can.CanError,
    TypeError,
    OverflowError,
)
_BINARY = frozenset({".blf", ".mf4"})
_TEXT_READERS: dict[str, Any] = {
    ".asc": can.ASCReader,
    ".log": can.CanutilsLogReader,
    ".trc": can.TRCReader,
    ".csv": can.CSVReader,
}


@runtime_checkable
class CanFrameSource(Protocol):
    """Anything frames can be received from one at a time; every ``can.BusABC`` is one."""

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """Return the next frame, or None if none came within ``timeout`` seconds."""
        ...


def check_interface(interface: str) -> None:
    """Refuse an interface name python-can does not know (no wait makes it appear)."""
    if interface not in can.VALID_INTERFACES:
        known = ", ".join(sorted(can.VALID_INTERFACES))
        raise CanError(f"unknown CAN interface {interface!r}; python-can knows: {known}")


def open_bus(
    interface: str,
    channel: str | int,
    bitrate: int | None = None,
    **options: Any,
) -> can.BusABC:
    """Open a python-can bus (socketcan, pcan, vector, virtual, ...) on ``channel``.

    Raises ``CanUnavailableError`` when the device is not there (an ``OSError`` with an
    errno: no such device, network down; python-can's initialisation or operation error),
    which a wait may end, and ``CanError`` for what no wait mends (a driver or library not
    installed, a bad setting).
    """
    check_interface(interface)
    if bitrate is not None:
        options["bitrate"] = bitrate
    try:
        return can.Bus(interface=interface, channel=channel, **options)
    except (can.CanError, OSError, ImportError, ValueError, TypeError, NameError) as err:
        # NameError: python-can's kvaser module when its canlib is missing.
        detail = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        message = f"cannot open CAN interface {interface!r} channel {channel!r}: {detail}"
        missing = isinstance(err, can.CanInterfaceNotImplementedError) or (
            isinstance(err, OSError) and err.errno is None  # "pcanbasic library not found."
        )
        absent = isinstance(err, (can.CanInitializationError, can.CanOperationError, OSError))
        if absent and not missing:
            raise CanUnavailableError(message) from err
        raise CanError(message) from err


def _formats() -> str:
    return ", ".join(f"{suffix} ({name})" for suffix, name in LOG_FORMATS.items())


_QUOTED = 3


@dataclass
class SkippedFrames:
    """Lines and frames of a CAN log left out as malformed or impossible, the first few quoted."""

    count: int = 0
    examples: list[str] = field(default_factory=list)
    rest_unreadable: str = ""
    """Set when a binary log breaks off: what stopped the reading (the frames after are lost)."""

    def add(self, where: str, text: str, why: str) -> None:
        """Count one skipped line or frame; quote it if it is among the first few."""
        self.count += 1
        if len(self.examples) < _QUOTED:
            quoted = text.strip()
            if len(quoted) > 80:
                quoted = quoted[:77] + "..."
            self.examples.append(f"{where}: {quoted!r}: {why}")

    def summary(self) -> str:
        """One line: how many were skipped, and the first ones."""
        parts = [f"{self.count} malformed lines or frames skipped"]
        if self.rest_unreadable and not self.count:
            parts = []
        if self.examples:
            parts.append("first: " + "; ".join(self.examples))
        if self.rest_unreadable:
            parts.append(f"the rest is unreadable: {self.rest_unreadable}")
        return "; ".join(parts)


class _Lines:
    """The lines handed to a python-can text reader, counted so a failure names its line."""

    def __init__(self, prelude: list[str], source: Iterator[str]) -> None:
        self._prelude = prelude
        self._source = source
        self.pulled: list[str] = []
        self.from_file = 0
        self.last = ""

    def __iter__(self) -> _Lines:
        return self

    def __next__(self) -> str:
        if len(self.pulled) < len(self._prelude):
            line = self._prelude[len(self.pulled)]
        else:
            line = next(self._source)
            self.from_file += 1
        self.pulled.append(line)
        self.last = line
        return line

    def readline(self) -> str:
        """The next line, or ``""`` at the end (what readers that read lines expect)."""
        try:
            return next(self)
        except StopIteration:
            return ""

    def close(self) -> None:
        """The real file is closed by ``read_log``."""


def read_log(
    path: str | os.PathLike[str], *, skipped: SkippedFrames | None = None
) -> Iterator[can.Message]:
    """Open a CAN log (ASC, BLF, candump .log, TRC, CSV, MDF4) and iterate over its frames.

    A malformed line, a frame that cannot be real (NaN or huge timestamp, an id over 29 bits,
    a classic frame of more than 8 bytes) or a binary log that breaks off (a BLF cut inside
    a container, or shorter than its header says) raises ``CanError`` naming the path and
    the line, unless ``skipped`` is given: then it is counted there and the reading goes on
    with the next line (``rest_unreadable`` for a binary log that breaks off). The file is
    opened before this returns, so a missing file, or an empty or unreadable header of a
    binary log, fails here.
    """
    name = os.fspath(path)
    suffix = pathlib.PurePath(name).suffix.lower()
    if suffix not in LOG_FORMATS:
        raise CanError(f"unsupported CAN log format {name!r}; accepted: {_formats()}")
    if suffix in _BINARY and os.path.isfile(name) and os.path.getsize(name) == 0:
        # What a logger that stopped before its header leaves: no log of this format at all.
        raise CanError(f"cannot read CAN log {name!r} ({LOG_FORMATS[suffix]}): the file is empty")
    if suffix == ".mf4":
        return _iterate_binary(_open_mdf(name), name, suffix, skipped)
    try:
        if suffix == ".blf":
            return _iterate_binary(_open_blf(name), name, suffix, skipped)
        stream = open(name, encoding="utf-8", errors="replace", newline=None)  # noqa: SIM115
    except _READ_ERRORS as err:
        raise CanError(f"cannot read CAN log {name!r} ({LOG_FORMATS[suffix]}): {err}") from err
    return _iterate_text(stream, name, suffix, skipped)


_BLF_HEADER = struct.Struct("<4sL")  # signature "LOGG", header size
_BLF_HEADER_SIZE = 144  # what Vector and python-can write
_BLF_OBJECT = struct.Struct("<4sHHLL")  # signature "LOBJ", header size, version, size, type


def _open_blf(name: str) -> Any:
    with open(name, "rb") as stream:
        head = stream.read(_BLF_HEADER.size)
        size = os.fstat(stream.fileno()).st_size
    if not b"LOGG".startswith(head[:4]):
        raise CanError(
            f"cannot read CAN log {name!r} (Vector BLF): not a BLF (it does not begin with 'LOGG')"
        )
    declared = _BLF_HEADER.unpack(head)[1] if len(head) == _BLF_HEADER.size else _BLF_HEADER_SIZE
    if size < max(declared, FILE_HEADER_STRUCT.size):
        raise CanError(
            f"cannot read CAN log {name!r} (Vector BLF): its header is cut short "
            f"({size} of its {declared} bytes)"
        )
    return can.LogReader(name)


def _blf_tear(name: str, reader: Any, frames: int) -> str:
    """How the BLF at ``name`` breaks off, "" if it does not; python-can reads it in silence.

    Its reader decompresses what there is of a cut container and stops at the end of the
    file, so the container objects are walked here (their headers only): the last one must
    end within the file, and the file must be as long as its header says, if it says.
    """
    with open(name, "rb") as stream:
        _, header_size = _BLF_HEADER.unpack(stream.read(_BLF_HEADER.size))
        size = os.fstat(stream.fileno()).st_size
        offset = header_size
        while offset < size:
            stream.seek(offset)
            head = stream.read(_BLF_OBJECT.size)
            if len(head) < _BLF_OBJECT.size:
                where = f"inside the header of the object at byte {offset}"
                break
            signature, _, _, obj_size, _ = _BLF_OBJECT.unpack(head)
            if signature != b"LOBJ" or obj_size < _BLF_OBJECT.size:
                return ""  # not a tear: python-can raises on it, or has read past it
            if offset + obj_size > size:
                where = (
                    f"inside the container at byte {offset} ({size - offset} of its "
                    f"{obj_size} bytes)"
                )
                break
            offset += obj_size + obj_size % 4  # the padding python-can reads, as written
        else:
            declared = int(getattr(reader, "file_size", 0) or 0)
            if declared <= size:
                return ""
            where = f"at byte {size}, where its header says {declared}"
    counted = int(getattr(reader, "object_count", 0) or 0)
    read = f"{frames} frames read" + (
        f" of the {counted} objects its header counts" if counted else ""
    )
    return f"the file breaks off {where}: {read}"


def _quiet_asammdf(unraisable: Any) -> None:
    """Drop what asammdf's ``MDF4.__del__`` raises on a file it failed to open."""
    # ``object`` is the ``MDF4.__del__`` function itself.
    if not str(getattr(unraisable.object, "__module__", "")).startswith("asammdf"):
        sys.__unraisablehook__(unraisable)


@contextlib.contextmanager
def _quiet_mdf() -> Iterator[None]:
    """Keep asammdf quiet: the CanError says what went wrong, in one line.

    It logs each damaged block with a traceback, and prints some tracebacks itself.
    """
    logger = logging.getLogger("asammdf")
    disabled, logger.disabled = logger.disabled, True
    sink = io.StringIO()
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            yield
    finally:
        logger.disabled = disabled


class _MdfReader:
    """python-can's MF4 reader, every failure of asammdf on a damaged file a ValueError.

    asammdf is a third-party parser of the whole file: found by fuzzing, a damaged MF4
    raises UnboundLocalError, IsalError and more besides its MdfException.
    """

    def __init__(self, reader: Any) -> None:
        self._reader = reader

    def __enter__(self) -> _MdfReader:
        self._reader.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self._reader.__exit__(*exc)

    def __iter__(self) -> Iterator[can.Message]:
        frames = iter(self._reader)
        while True:
            try:
                with _quiet_mdf():
                    msg = next(frames)
            except StopIteration:
                return
            except Exception as err:  # see the class docstring
                raise ValueError(f"{type(err).__name__}: {err}") from err
            yield msg


def _open_mdf(name: str) -> _MdfReader:
    if importlib.util.find_spec("asammdf") is None:
        raise CanError(f"reading the ASAM MDF4 log {name!r} needs asammdf: {MDF_INSTALL}")
    message = ""
    # asammdf's destructor of a half-opened file raises; without this the one-line error
    # comes with "Exception ignored in MDF4.__del__" and its traceback on stderr.
    hook, sys.unraisablehook = sys.unraisablehook, _quiet_asammdf
    try:
        with _quiet_mdf():
            try:
                return _MdfReader(can.LogReader(name))
            except Exception as err:  # any failure of the parser is a damaged file (above)
                message = f"{type(err).__name__}: {err}".splitlines()[0]
            gc.collect()  # the failed reader dies here, under the quiet hook
    finally:
        sys.unraisablehook = hook
    raise CanError(f"cannot read CAN log {name!r} (ASAM MDF4): {message}")


def _reject(skipped: SkippedFrames | None, name: str, suffix: str, where: str, text: str,
            why: str) -> None:  # fmt: skip
    if skipped is None:
        raise CanError(f"{name!r} ({LOG_FORMATS[suffix]}) {where}: {text.strip()[:80]!r}: {why}")
    skipped.add(where, text, why)


def _iterate_text(
    stream: TextIO, name: str, suffix: str, skipped: SkippedFrames | None
) -> Iterator[can.Message]:
    """Read a text log with python-can's reader, restarting it after each bad line.

    The lines a reader consumed before its first frame (a header: ASC base and date, TRC
    version and columns, the CSV column names) are fed again to each restarted reader.
    """
    cls = _TEXT_READERS[suffix]
    source = iter(stream)
    prelude: list[str] | None = None
    line_number = 0  # lines of the file consumed by readers before the current one
    with stream, _ReaderWarnings() as warned:
        while True:
            lines = _Lines(prelude or [], source)
            warned.lines = lines
            reader = cls(file=lines)
            try:
                for msg in reader:
                    if prelude is None:
                        prelude = lines.pulled[:-1]
                    problem = frame_problem(msg)
                    if problem is None and suffix == ".log":
                        problem = _candump_id_problem(lines.last)
                    for where, text, why, this_frame in warned.drain(line_number):
                        if this_frame and problem is None:
                            problem = why  # python-can warned and went on with a guess
                        else:
                            _reject(skipped, name, suffix, where, text, why)
                    if problem is not None:
                        where = f"line {line_number + lines.from_file}"
                        _reject(skipped, name, suffix, where, lines.last, problem)
                        continue
                    yield msg
                for where, text, why, _ in warned.drain(line_number):
                    _reject(skipped, name, suffix, where, text, why)
                return
            except _READ_ERRORS as err:
                if prelude is None:
                    prelude = lines.pulled[:-1]
                if lines.from_file == 0:
                    # The header itself fails when read again: nothing more can be read.
                    raise CanError(f"corrupt CAN log {name!r}: its header fails: {err}") from err
                where = f"line {line_number + lines.from_file}"
                detail = f"{type(err).__name__}: {err}".strip()
                _reject(skipped, name, suffix, where, lines.last, detail.splitlines()[0])
            line_number += lines.from_file


class _ReaderWarnings(logging.Handler):
    """Turns python-can's reader warnings into skipped lines, rather than a log line lost.

    Its text readers log a line they cannot parse (TRC) or a DLC they doubt (ASC) and go on.
    """

    def __init__(self, loggers: tuple[str, ...] = ("can.io.trc", "can.io.asc")) -> None:
        super().__init__(logging.WARNING)
        self._loggers = loggers
        self.lines: _Lines | None = None
        self._pending: list[tuple[str, str, str, bool]] = []
        self._saved: list[tuple[logging.Logger, bool]] = []

    def emit(self, record: logging.LogRecord) -> None:
        """Keep the warning with the line the reader was on."""
        lines = self.lines
        text = lines.last if lines is not None else ""
        if record.name == "can.io.trc" and not text.strip():
            # TRC parses the line that ended its header as a frame, even when it is blank
            # (a blank line after the header; "" for an empty file) and says it failed;
            # blank lines anywhere else it skips. Neither is a malformed line.
            return
        # TRC drops the line it warns about; ASC warns about the frame it is building.
        this_frame = record.name == "can.io.asc"
        self._pending.append((str(lines.from_file if lines else 0), text, record.getMessage(),
                              this_frame))  # fmt: skip

    def drain(self, offset: int) -> list[tuple[str, str, str, bool]]:
        """The warnings since the last call, with their file line numbers."""
        out = [(f"line {offset + int(n)}", t, w, f) for n, t, w, f in self._pending]
        self._pending.clear()
        return out

    def __enter__(self) -> _ReaderWarnings:
        for name in self._loggers:
            logger = logging.getLogger(name)
            self._saved.append((logger, logger.propagate))
            logger.addHandler(self)
            logger.propagate = False
        return self

    def __exit__(self, *_: object) -> None:
        for logger, propagate in self._saved:
            logger.removeHandler(self)
            logger.propagate = propagate


_CAN_ERR_FLAG = 0x2000_0000
_CAN_ERR_BUSERROR = 0x80


def _candump_id_problem(line: str) -> str | None:
    """An id python-can would silently cut to 29 bits (it masks them), as the log wrote it."""
    token = next((t for t in line.split() if "#" in t), "")
    text = token.split("#", 1)[0]
    try:
        value = int(text, 16)
    except ValueError:
        return None
    error_frame = value & _CAN_ERR_FLAG and value & _CAN_ERR_BUSERROR and value <= 0x3FFF_FFFF
    if len(text) > 8 or (value > 0x1FFF_FFFF and not error_frame):
        return f"identifier {text} has more than 29 bits"
    return None


def _iterate_binary(
    reader: Any, name: str, suffix: str, skipped: SkippedFrames | None
) -> Iterator[can.Message]:
    index = 0
    cause: Exception | None = None
    broken = ""
    with reader, _ReaderWarnings(("can.io.blf",)) as warned:
        try:
            for msg in reader:
                index += 1
                for _, _, why, _ in warned.drain(0):
                    # BLF skips an object it cannot read (an unknown compression...) and says so.
                    _reject(skipped, name, suffix, f"before frame {index}", "", why)
                problem = frame_problem(msg)
                if problem is not None:
                    _reject(skipped, name, suffix, f"frame {index}", repr(msg), problem)
                    continue
                yield msg
            for _, _, why, _ in warned.drain(0):
                _reject(skipped, name, suffix, f"after frame {index}", "", why)
        except _READ_ERRORS as err:
            # Anything else is a bug and should keep its traceback.
            cause = err
            broken = f"{type(err).__name__}: {err}"
        # A cut in an object's headers fails in python-can ("error: unpack requires..."),
        # one in a container's data does not: both are said as the cut they are.
        if suffix == ".blf" and (cause is None or isinstance(cause, struct.error)):
            broken = _blf_tear(name, reader, index) or broken
    if not broken:
        return
    if skipped is None:
        raise CanError(
            f"corrupt CAN log {name!r} ({LOG_FORMATS[suffix]}) after frame {index}: {broken}"
        ) from cause
    skipped.rest_unreadable = f"after frame {index}: {broken}"
