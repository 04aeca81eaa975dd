"""``.rrd`` cuts of events: the viewer's save path over a few seconds either side of each.

A cut is what ``zsd-replay view REC --start S --end E --save F.rrd`` writes, so the file a
report links to and the command it prints show the same thing. rerun is imported by
``zsd_replay.viewer`` only, when the first cut is written.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from zsd_replay.atomic import atomic_path
from zsd_replay.config import DetectorConfig
from zsd_replay.errors import ZsdError
from zsd_replay.gate.events import Event
from zsd_replay.gate.rule import GateConfig
from zsd_replay.recording import RecordingReader
from zsd_replay.replay.engine import ReplayOptions

__all__ = ["CUT_PAD_S", "Cut", "cut_name", "cut_window", "write_cut", "write_event_cuts"]

CUT_PAD_S = 3.0
"""Seconds of context a cut keeps before and after its event."""
_NS = 1_000_000_000


@dataclass(frozen=True, slots=True)
class Cut:
    """One event's cut: its window in log time and the ``.rrd`` written."""

    index: int
    start_ns: int
    end_ns: int
    path: Path


def cut_window(
    start_ns: int, end_ns: int, recording_start: int, pad_s: float = CUT_PAD_S
) -> tuple[int, int]:
    """The log-time window of an event's cut: ``pad_s`` either side, never before the start."""
    pad = int(pad_s * _NS)
    return max(recording_start, start_ns - pad), end_ns + pad


def cut_name(stem: str, index: int, kind: str) -> str:
    """The file name of event ``index`` (from 1) of recording ``stem``."""
    return f"{stem}.event{index:02d}.{kind}.rrd"


def write_cut(
    reader: RecordingReader,
    config: DetectorConfig,
    start_ns: int,
    end_ns: int,
    path: Path,
    *,
    gate_config: GateConfig | None = None,
) -> Path:
    """Write the ``.rrd`` of ``reader`` between two log times to ``path`` (atomically).

    ``gate_config``: the vehicle's gate, as ``view --vehicle`` would run it.
    """
    from zsd_replay.viewer import ViewMode, view_recording

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            view_recording(
                reader,
                config,
                ReplayOptions(start=start_ns, end=end_ns),
                mode=ViewMode.SAVE,
                rrd_path=tmp,
                gate_config=gate_config,
            )
    except OSError as err:
        raise ZsdError(f"{path}: cannot write: {err.strerror or err}") from err
    return path


def write_event_cuts(
    reader: RecordingReader,
    config: DetectorConfig,
    events: Sequence[Event],
    outdir: Path,
    *,
    stem: str,
    pad_s: float = CUT_PAD_S,
    gate_config: GateConfig | None = None,
) -> list[Cut]:
    """One ``.rrd`` per event of ``reader``'s recording in ``outdir``, in the events' order."""
    origin = reader.summary().start_time or 0
    cuts = []
    for i, event in enumerate(events, start=1):
        start, end = cut_window(event.start_ns, event.end_ns, origin, pad_s)
        target = outdir / cut_name(stem, i, event.kind.value)
        path = write_cut(reader, config, start, end, target, gate_config=gate_config)
        cuts.append(Cut(i, start, end, path))
    return cuts
