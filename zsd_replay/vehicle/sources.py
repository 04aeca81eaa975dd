"""Where CAN frames come from: a live python-can bus or a CAN log file."""

from __future__ import annotations

import gc
import importlib.util
import os
import pathlib
import struct
import sys
import zlib
from collections.abc import Iterator
from typing import Any, Protocol, runtime_checkable

import can
from can.io.blf import BLFParseError

from zsd_replay.errors import CanError

__all__ = ["LOG_FORMATS", "MDF_INSTALL", "CanFrameSource", "open_bus", "read_log"]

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
)


@runtime_checkable
class CanFrameSource(Protocol):
    """Anything frames can be received from one at a time; every ``can.BusABC`` is one."""

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """Return the next frame, or None if none came within ``timeout`` seconds."""
        ...


def open_bus(
    interface: str,
    channel: str | int,
    bitrate: int | None = None,
    **options: Any,
) -> can.BusABC:
    """Open a python-can bus (socketcan, pcan, vector, virtual, ...) on ``channel``."""
    if interface not in can.VALID_INTERFACES:
        known = ", ".join(sorted(can.VALID_INTERFACES))
        raise CanError(f"unknown CAN interface {interface!r}; python-can knows: {known}")
    if bitrate is not None:
        options["bitrate"] = bitrate
    try:
        return can.Bus(interface=interface, channel=channel, **options)
    except (can.CanError, OSError, ImportError, ValueError, TypeError) as err:
        detail = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CanError(
            f"cannot open CAN interface {interface!r} channel {channel!r}: {detail}"
        ) from err


def _formats() -> str:
    return ", ".join(f"{suffix} ({name})" for suffix, name in LOG_FORMATS.items())


def read_log(path: str | os.PathLike[str]) -> Iterator[can.Message]:
    """Open a CAN log (ASC, BLF, candump .log, TRC, CSV, MDF4) and iterate over its frames.

    The file is opened before this returns, so a missing file fails here; a corrupt one
    fails when iteration reaches the damage. Both raise CanError naming the path.
    """
    name = os.fspath(path)
    suffix = pathlib.PurePath(name).suffix.lower()
    if suffix not in LOG_FORMATS:
        raise CanError(f"unsupported CAN log format {name!r}; accepted: {_formats()}")
    if suffix == ".mf4":
        return _iterate(_open_mdf(name), name, suffix)
    try:
        reader = can.LogReader(name)
    except _READ_ERRORS as err:
        raise CanError(f"cannot read CAN log {name!r} ({LOG_FORMATS[suffix]}): {err}") from err
    return _iterate(reader, name, suffix)


def _quiet_asammdf(unraisable: Any) -> None:
    """Drop what asammdf's ``MDF4.__del__`` raises on a file it failed to open."""
    # ``object`` is the ``MDF4.__del__`` function itself.
    if not str(getattr(unraisable.object, "__module__", "")).startswith("asammdf"):
        sys.__unraisablehook__(unraisable)


def _open_mdf(name: str) -> Any:
    if importlib.util.find_spec("asammdf") is None:
        raise CanError(f"reading the ASAM MDF4 log {name!r} needs asammdf: {MDF_INSTALL}")
    message = ""
    # asammdf's destructor of a half-opened file raises; without this the one-line error
    # comes with "Exception ignored in MDF4.__del__" and its traceback on stderr.
    hook, sys.unraisablehook = sys.unraisablehook, _quiet_asammdf
    try:
        try:
            return can.LogReader(name)
        except Exception as err:  # asammdf's MdfException is a bare Exception
            if not isinstance(err, _READ_ERRORS) and type(err).__name__ != "MdfException":
                raise
            message = f"{type(err).__name__}: {err}".splitlines()[0]
        gc.collect()  # the failed reader dies here, under the quiet hook
    finally:
        sys.unraisablehook = hook
    raise CanError(f"cannot read CAN log {name!r} (ASAM MDF4): {message}")


def _iterate(reader: Any, name: str, suffix: str) -> Iterator[can.Message]:
    with reader:
        try:
            yield from reader
        except _READ_ERRORS as err:
            # Anything else is a bug and should keep its traceback.
            raise CanError(
                f"corrupt CAN log {name!r} ({LOG_FORMATS[suffix]}): {type(err).__name__}: {err}"
            ) from err
