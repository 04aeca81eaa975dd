"""Line edits of a vehicle file's TOML text that keep every other line and comment as written.

``calibrate`` writes its mask and its sensitivity into a file a person may have written by
hand. ``tomllib`` reads TOML but does not write it, so the edits work on lines: find a
``[table]`` header, the lines up to the next one, and replace keys there. Each edit is then
read back and compared with what it should have done (:func:`rounded` both sides), so that a
form these edits cannot follow (inline tables, dotted keys) is refused, not misread.
"""

from __future__ import annotations

import re
from typing import Any

from zsd_replay.errors import ConfigError

__all__ = ["loads_edited", "rounded", "section_end", "section_name"]

_HEADER = re.compile(r"^\s*\[\s*([^\[\]]+?)\s*\]\s*(#.*)?$")


def section_name(line: str) -> str | None:
    """The dotted name of the ``[table]`` that ``line`` opens; None for any other line."""
    m = _HEADER.match(line)
    if m is None or line.lstrip().startswith("[["):
        return None
    return ".".join(part.strip().strip('"') for part in m.group(1).split("."))


def section_end(lines: list[str], header: int) -> int:
    """The index of the first line after the table whose header is ``lines[header]``."""
    end = header + 1
    while (
        end < len(lines)
        and section_name(lines[end]) is None
        and not lines[end].lstrip().startswith("[[")
    ):
        end += 1
    return end


def loads_edited(text: str, what: str) -> dict[str, Any]:
    """``text`` (an edited vehicle file) read back; not TOML is refused, ``what`` to set by hand."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(
            f"the edited vehicle file is not TOML ({err}): set {what} by hand"
        ) from err


def rounded(value: Any, *, drop_empty: bool = False) -> Any:
    """``value`` with floats rounded to 5 places, for comparing a table with its edit.

    ``drop_empty``: leave out empty tables too (an edit that removed a table's last key
    leaves its header).
    """
    if isinstance(value, dict):
        return {
            k: rounded(v, drop_empty=drop_empty)
            for k, v in value.items()
            if not (drop_empty and v == {})
        }
    if isinstance(value, list):
        return [rounded(v, drop_empty=drop_empty) for v in value]
    if isinstance(value, float):
        return round(value, 5)
    return value
