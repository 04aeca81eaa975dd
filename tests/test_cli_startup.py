"""The CLI starts without the heavy libraries: each command imports what it needs itself."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "recordings" / "static_osd.mcap"

# rerun, ray, python-can and cantools take most of a second to import between them; cv2 and
# the simulator and benchmarks are only for the commands that run the detector.
HEAVY = ("rerun", "ray", "cantools", "can", "cv2", "zsd_replay.synth", "zsd_replay.bench")

_PROBE = """
import json, sys
import zsd_replay.cli
args = json.loads(sys.argv[1])
if args:
    try:
        zsd_replay.cli.main(args, prog_name="zsd-replay")
    except SystemExit as done:
        code = done.code
    else:
        code = 0
    assert code == 0 or sys.argv[3] == "any", code
heavy = json.loads(sys.argv[2])
print(json.dumps(sorted(m for m in heavy if m in sys.modules)))
"""


def _imported(*args: str, exit_ok: bool = True) -> list[str]:
    """The heavy modules loaded after running ``zsd-replay ARGS`` in a fresh interpreter.

    The command must exit 0 unless ``exit_ok`` is false.
    """
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(list(args)), json.dumps(HEAVY),
         "zero" if exit_ok else "any"],
        env=env, capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    return list(json.loads(result.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize(
    "args",
    [(), ("--help",), ("info", str(SAMPLE)), ("record", "--help"), ("view", "--help")],
    ids=["import", "help", "info", "record-help", "view-help"],
)
def test_start_up_imports_no_heavy_library(args: tuple[str, ...]) -> None:
    assert _imported(*args) == []


def test_the_probe_sees_what_a_command_imports(tmp_path: Path) -> None:
    # `synth` checks its scenario against the simulator's list: the probe must see that
    # import, or an empty list above proves nothing.
    out = tmp_path / "never.mcap"
    loaded = _imported("synth", "nosuch", "-o", str(out), exit_ok=False)
    assert "zsd_replay.synth" in loaded
    assert not out.exists()
