"""Times given on the command line: seconds into a recording, or a UTC time of day.

And seconds into a recording as they are shown, so that one shown can be given back.
"""

from __future__ import annotations

import datetime as dt
import math
import re

from zsd_replay.errors import ZsdError

__all__ = ["format_seconds", "parse_time"]

_CLOCK = re.compile(r"^(\d{1,2}):(\d{2})(?::(\d{2}(?:\.\d+)?))?$")
_NS = 1_000_000_000
_MS = 1_000_000
_MAX_SECONDS = 1e9  # 31 years into a recording: beyond any, and within a log time's range


def parse_time(text: str, recording_start: int) -> int:
    """A log time in ns from ``text``, which may take three forms.

    ``12.5``: seconds after the recording's start; ``1781000032480000000ns``: an absolute
    log time; ``14:02[:30]``: a UTC time of day on the recording's start date, for "it
    braked at 14:02".
    """
    s = text.strip()
    try:
        if s.endswith("ns"):
            ns = int(s[:-2])
            if not 0 <= ns < 2**63:
                raise ValueError(s)  # an MCAP log time is unsigned 64-bit, ours under 2^63
            return ns
        clock = _CLOCK.match(s)
        if clock:
            hours, minutes = int(clock.group(1)), int(clock.group(2))
            seconds = float(clock.group(3) or 0.0)
            if hours > 23 or minutes > 59 or seconds >= 60:
                raise ValueError(s)
            day = dt.datetime.fromtimestamp(recording_start / _NS, tz=dt.timezone.utc).date()
            midnight = dt.datetime(day.year, day.month, day.day, tzinfo=dt.timezone.utc)
            return int(midnight.timestamp()) * _NS + round(
                (hours * 3600 + minutes * 60 + seconds) * _NS
            )
        value = float(s)
    except ValueError as err:
        raise ZsdError(
            f"time {text!r}: expected seconds into the recording (12.5), HH:MM[:SS] UTC, "
            "or an absolute log time such as 1781000032480000000ns"
        ) from err
    if not math.isfinite(value) or value > _MAX_SECONDS:
        raise ZsdError(f"time {text!r}: must be a number of seconds up to {_MAX_SECONDS:g}")
    if value < 0:
        raise ZsdError(f"time {text!r}: must not be negative")
    return recording_start + round(value * _NS)


def format_seconds(ns: int) -> str:
    """``ns`` as seconds to the millisecond (``0.533``), truncated as a clock is.

    The rule of the UTC time of day shown beside it (``review.clock_time``), so the two
    forms of one instant agree. Truncated, not rounded: a shown start given back as
    ``--start`` (which keeps ``start <= log_time``) is at or before the instant, never
    after it, where the window would lose the event's first frame.
    """
    ms = ns // _MS  # floor: earlier, also before the origin
    sign = "-" if ms < 0 else ""
    return f"{sign}{abs(ms) // 1000}.{abs(ms) % 1000:03d}"
