"""Small simulated recordings for the desk tools (events, view), built once per test session.

- ``idle``: engine idling at a standstill; the CAN model injects one FALSE brake demand.
- ``slow``: driving at 5-20 km/h with consistent CAN; its one brake demand is genuine.
- ``results``: ``replay idle --copy-inputs``: results, overlays and every input.

Checked with ``zsd-replay replay``/``eval``: the default profile gets both clips right
(idle: vibration after warm-up; slow: moving), so the events found are the true ones.
"""

from __future__ import annotations

import functools
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from click.testing import CliRunner

from zsd_replay.cli import main
from zsd_replay.recording import RecordingReader
from zsd_replay.synth.record import TRUTH_ATTACHMENT

SIZE = "352x288"
SECONDS = "3"


@dataclass(frozen=True)
class DeskData:
    root: Path
    idle: Path
    slow: Path
    results: Path


def invoke(*args: str) -> Any:
    result = CliRunner().invoke(main, list(args), catch_exceptions=False)
    return result


@functools.cache
def desk_data() -> DeskData:
    root = Path(tempfile.mkdtemp(prefix="zsd-desk-"))
    paths = {}
    for scenario in ("idle", "slow"):
        path = root / f"{scenario}.mcap"
        out = invoke("synth", scenario, "-o", str(path), "--seconds", SECONDS, "--size", SIZE)
        assert out.exit_code == 0, out.output
        paths[scenario] = path
    results = root / "idle_results.mcap"
    out = invoke("replay", str(paths["idle"]), "--copy-inputs", "-o", str(results))
    assert out.exit_code == 0, out.output
    return DeskData(root, paths["idle"], paths["slow"], results)


def truth(path: Path) -> dict[str, Any]:
    with path.open("rb") as stream:
        data: dict[str, Any] = json.loads(RecordingReader(stream).attachment_data(TRUTH_ATTACHMENT))
    return data
