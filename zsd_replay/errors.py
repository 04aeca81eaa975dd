"""The one error hierarchy of zsd-replay: every expected failure is a ``ZsdError``."""

from __future__ import annotations

__all__ = [
    "CanError",
    "CanUnavailableError",
    "ConfigError",
    "OutputError",
    "RecordingError",
    "SourceError",
    "ZsdError",
]


class ZsdError(Exception):
    """Base of every error that zsd-replay raises on bad input or a failed resource."""


class ConfigError(ZsdError):
    """A configuration value is missing, of the wrong type or out of range."""


class RecordingError(ZsdError):
    """An MCAP recording cannot be read or written as asked."""


class CanError(ZsdError):
    """A CAN interface, log or DBC file cannot be used."""


class CanUnavailableError(CanError):
    """A CAN interface that is installed but whose device is not there (yet).

    An adapter not plugged in or not yet enumerated, an interface down or still loading: a
    wait can end it, unlike a driver that is missing or a bad setting (a plain ``CanError``).
    """


class OutputError(ZsdError):
    """An output cannot be written: its disk is full or read-only (nothing of the input's).

    Or its name is a symbolic link that leads to no place for a file.
    """


class SourceError(ZsdError):
    """A camera, video file or stream cannot be opened or read."""
