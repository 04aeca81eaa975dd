"""A video turned into a labelled recording through the CLI, with a real CAN log beside it."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import can
from click.testing import CliRunner

from zsd_replay.cli import main
from zsd_replay.vehicle.j1939 import CCVS1_PGN, build_id, encode_ccvs1


def import_with_speed(
    video: Path, states: Sequence[str], *, speed_kmh: float, seconds: float
) -> Path:
    """``zsd-replay import`` of ``video`` with CCVS1 at ``speed_kmh`` (20 Hz, a BLF log over
    ``seconds``) and ``states`` as its labels, frame by frame; the recording beside it."""
    folder = video.parent
    log = folder / f"{video.stem}.blf"
    with can.Logger(str(log)) as writer:
        for k in range(int(seconds * 20) + 1):
            writer.on_message_received(
                can.Message(
                    timestamp=1_700_000_000.0 + k * 0.05,
                    arbitration_id=build_id(CCVS1_PGN, 0, priority=6),
                    is_extended_id=True,
                    data=encode_ccvs1(speed_kmh),
                )
            )
    labels = folder / f"{video.stem}.csv"
    labels.write_text(
        "frame,state\n" + "".join(f"{i},{s}\n" for i, s in enumerate(states)), "utf-8"
    )
    rec = folder / f"{video.stem}.mcap"
    result = CliRunner().invoke(
        main, ["import", str(video), "--can", str(log), "--labels", str(labels), "-o", str(rec)]
    )
    assert result.exit_code == 0, result.output
    return rec
