"""What makes a CAN frame impossible: such a frame is rejected, never decoded into a signal."""

from __future__ import annotations

import math

import can

__all__ = ["MAX_TIMESTAMP_S", "frame_problem"]

MAX_TIMESTAMP_S = 9.2e9
"""Latest plausible timestamp (year 2261): the messages' int64 nanoseconds end at 9.22e9 s."""

_MAX_EXTENDED_ID = 0x1FFF_FFFF  # 29 bits
_MAX_STANDARD_ID = 0x7FF  # 11 bits
_FD_LENGTHS = frozenset({0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64})


def frame_problem(msg: can.Message) -> str | None:
    """Why ``msg`` cannot be a real frame (one line), or ``None`` if it can."""
    try:
        timestamp = float(msg.timestamp)
    except (TypeError, ValueError, OverflowError):
        return f"timestamp {msg.timestamp!r} is not a number"
    if not math.isfinite(timestamp):
        return f"timestamp {timestamp!r} is not finite"
    if not -MAX_TIMESTAMP_S <= timestamp <= MAX_TIMESTAMP_S:
        return f"timestamp {timestamp!r} s is out of range (at most {MAX_TIMESTAMP_S:g} s)"
    can_id = msg.arbitration_id
    if not isinstance(can_id, int) or can_id < 0:
        return f"identifier {can_id!r} is not a CAN identifier"
    if msg.is_error_frame:
        return None  # an error frame's id and data carry error flags, not a message
    limit = _MAX_EXTENDED_ID if msg.is_extended_id else _MAX_STANDARD_ID
    if can_id > limit:
        kind = "29-bit extended" if msg.is_extended_id else "11-bit standard"
        return f"identifier {can_id:#x} does not fit a {kind} id (at most {limit:#x})"
    size = len(msg.data) if msg.data is not None else 0
    dlc = msg.dlc
    if not msg.is_remote_frame and dlc != size and not (not msg.is_fd and dlc > 8 and size == 8):
        # A line that lost a byte: the DLC it declares is the better witness.
        return f"frame {can_id:#x} declares {dlc} data bytes but carries {size}"
    if msg.is_fd:
        if size not in _FD_LENGTHS:
            return f"CAN FD frame {can_id:#x} has {size} data bytes, not a valid FD length"
    elif size > 8:
        return f"classic CAN frame {can_id:#x} has {size} data bytes (at most 8)"
    return None
