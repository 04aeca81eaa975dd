"""Regenerate ``zsd_replay/recording/_generated/`` from ``schemas/zsd/*.proto``.

Usage: ``python scripts/gen_protos.py [OUT_DIR]`` (default: the checked-in package). The output
is byte-reproducible: protoc is run on relative paths from the repository root, files are
written in sorted order, and protoc's absolute imports of sibling files are rewritten to the
package path so the generated modules import wherever the package is installed.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCHEMAS = ROOT / "schemas"
PROTO_PACKAGE = "zsd"
PY_PACKAGE = "zsd_replay.recording._generated"
DEFAULT_OUT = ROOT / "zsd_replay" / "recording" / "_generated"

_INIT = '"""Code generated from schemas/zsd/*.proto by scripts/gen_protos.py; do not edit."""\n'
_IMPORT = re.compile(rf"^from {PROTO_PACKAGE} import ", re.MULTILINE)


def generate(out_dir: Path) -> list[Path]:
    """Write the generated modules into ``out_dir`` (replacing it) and return their paths."""
    from grpc_tools import protoc  # dev dependency: only needed to regenerate

    protos = sorted(
        p.relative_to(SCHEMAS).as_posix() for p in (SCHEMAS / PROTO_PACKAGE).glob("*.proto")
    )
    if not protos:
        raise SystemExit(f"no .proto files under {SCHEMAS / PROTO_PACKAGE}")
    with tempfile.TemporaryDirectory() as tmp:
        include = Path(protoc.__file__).parent / "_proto"
        args = [
            "grpc_tools.protoc",
            "-I.",
            f"-I{include}",
            f"--python_out={tmp}",
            f"--pyi_out={tmp}",
            *protos,
        ]
        cwd = os.getcwd()
        os.chdir(SCHEMAS)
        try:
            status = protoc.main(args)
        finally:
            os.chdir(cwd)
        if status != 0:
            raise SystemExit(f"protoc failed with status {status}")
        if out_dir.exists():
            shutil.rmtree(out_dir)
        (out_dir / PROTO_PACKAGE).mkdir(parents=True)
        (out_dir / "__init__.py").write_text(_INIT)
        (out_dir / PROTO_PACKAGE / "__init__.py").write_text(_INIT)
        written = []
        for src in sorted((Path(tmp) / PROTO_PACKAGE).iterdir()):
            text = _IMPORT.sub(f"from {PY_PACKAGE}.{PROTO_PACKAGE} import ", src.read_text())
            dst = out_dir / PROTO_PACKAGE / src.name
            dst.write_text(text)
            written.append(dst)
    return written


def main(argv: list[str]) -> int:
    """Command-line entry: regenerate into ``argv[1]`` or the checked-in package."""
    out = Path(argv[1]) if len(argv) > 1 else DEFAULT_OUT
    for path in generate(out):
        print(path.relative_to(out) if path.is_relative_to(out) else path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
