"""kill -9 of a real ``record`` process at seeded random moments, then the restart's recovery."""

from __future__ import annotations

from pathlib import Path

import pytest

from zsd_replay.recorder.killtest import kill_series
from zsd_replay.recording import RecoverOutcome


@pytest.mark.slow
def test_kill_9_at_random_moments_keeps_every_closed_chunk_and_says_what_it_lost(
    tmp_path: Path, long_clip: Path
) -> None:
    results = kill_series(long_clip, tmp_path, 3, seed=16, max_delay_s=3.0)
    for r in results:
        assert r.open_segments == 1 and r.empty_segments == 0, r  # the header is always there
        assert r.messages > 0, r
        # A crash always lost the writer's open chunk: never "nothing lost".
        assert r.reported, r
        assert all(seg.outcome is not RecoverOutcome.NOTHING_LOST for seg in r.recovered), r
        assert not list(tmp_path.glob("*/*.open")), r
