"""``import`` from files: a video, a CAN log and a labels CSV by path into a recording file."""

from __future__ import annotations

from pathlib import Path

from zsd_replay.atomic import atomic_binary
from zsd_replay.errors import SourceError
from zsd_replay.sources.importer import ImportReport, import_recording, read_label_csv
from zsd_replay.vehicle import load_dbc

__all__ = ["import_file"]


def import_file(
    video: Path,
    output: Path,
    *,
    can_log: Path | None = None,
    labels: Path | None = None,
    dbc: Path | None = None,
    can_offset_s: float = 0.0,
    vehicle_id: str = "imported",
    strict: bool = False,
) -> ImportReport:
    """``import_recording`` of the files at these paths into a new recording at ``output``.

    Every input is checked before ``output`` is written. It is written under a temporary
    name and renamed when whole (``atomic_binary``): a failed or interrupted import leaves
    no partial recording behind, and ``output`` keeps what it held. ``strict``: see
    ``import_recording``.
    """
    if not video.is_file():
        raise SourceError(f"{video}: no such file")
    parsed = None
    if labels is not None:
        try:
            with labels.open(encoding="utf-8", newline="") as stream:
                parsed = read_label_csv(stream, source=str(labels))
        except (OSError, UnicodeDecodeError) as err:
            raise SourceError(f"{labels}: cannot read labels: {err}") from err
    db = load_dbc(dbc) if dbc is not None else None
    with atomic_binary(output) as out:
        return import_recording(
            str(video),
            out,
            can_log=str(can_log) if can_log is not None else None,
            labels=parsed,
            can_offset_s=can_offset_s,
            dbc=db,
            vehicle_id=vehicle_id,
            strict=strict,
        )
