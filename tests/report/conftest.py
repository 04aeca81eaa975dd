"""The fleet the report tests share: a real batch with its report, built once."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.desk_data import DeskData, desk_data, invoke
from zsd_replay.report.fleet import INDEX_NAME


@pytest.fixture(scope="session")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A batch of the idle and slow clips and a torn copy, with its report and cuts."""
    data: DeskData = desk_data()
    root = tmp_path_factory.mktemp("fleet")
    recs = root / "recs"
    recs.mkdir()
    shutil.copy(data.idle, recs / "idle.mcap")
    shutil.copy(data.slow, recs / "slow.mcap")
    whole = data.idle.read_bytes()
    (recs / "torn.mcap").write_bytes(whole[: len(whole) // 3])
    out, report = root / "out", root / "report"
    result = invoke(
        "batch", str(recs), "-o", str(out), "--workers", "2", "--report", str(report), "--cuts"
    )
    assert result.exit_code == 3, result.output  # the torn recording failed
    assert f"report: {report / INDEX_NAME}" in result.output
    return {"recs": recs, "out": out, "report": report}
