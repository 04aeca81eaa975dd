from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CHECKED_IN = ROOT / "zsd_replay" / "recording" / "_generated"


def _files(root: Path) -> dict[str, bytes]:
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.suffix in {".py", ".pyi"}
    }


def test_checked_in_generated_code_matches_the_schemas(tmp_path: Path) -> None:
    out = tmp_path / "gen"
    subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "gen_protos.py"), str(out)],
        check=True,
        capture_output=True,
    )
    fresh, checked_in = _files(out), _files(CHECKED_IN)
    assert sorted(fresh) == sorted(checked_in), "run `python scripts/gen_protos.py`"
    stale = [name for name in fresh if fresh[name] != checked_in[name]]
    assert not stale, f"stale generated code {stale}: run `python scripts/gen_protos.py`"


def test_every_proto_file_is_generated() -> None:
    protos = {p.stem for p in (ROOT / "schemas" / "zsd").glob("*.proto")}
    generated = {p.name.removesuffix("_pb2.py") for p in (CHECKED_IN / "zsd").glob("*_pb2.py")}
    assert protos == generated
