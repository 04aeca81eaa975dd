"""Flip bits and cut a recording at seeded offsets inside every record kind; tabulate recover.

Usage: python scripts/damage_table.py [--per-kind 200] [--seed 16]

For each kind: how often recover said nothing lost / some lost / nothing read, and how
often its output held a record the input did not (must be 0) or said "nothing lost"
while lacking something (must be 0).
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.recording.conftest import can_and_camera, write_recording
from tests.recording.test_damage import KINDS, _cases, _recover, content
from zsd_replay.recording.recover import RECOVERED_NAME, RecoverOutcome


def main() -> None:
    """Print one row per record kind and damage."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-kind", type=int, default=200)
    parser.add_argument("--seed", type=int, default=16)
    args = parser.parse_args()
    data = write_recording(can_and_camera(), chunk_size=4096)
    original = content(data)
    print(f"{'record kind':<14} {'damage':<9} {'nothing lost':>12} {'some lost':>9} "
          f"{'none read':>9} {'passed off':>10}")  # fmt: skip
    bad = 0
    for kind in KINDS:
        for damage in ("bit flip", "cut"):
            counts: Counter[str] = Counter()
            for at, bit in _cases(data, kind, args.per_kind, seed=args.seed):
                if damage == "bit flip":
                    broken = bytearray(data)
                    broken[at] ^= 1 << bit
                    case = bytes(broken)
                else:
                    case = data[:at]
                outcome, got, _ = _recover(case)
                counts[outcome.name] += 1
                # recover's own record of what was lost is no metadata passed off as good
                told = {m for m in got.metadata if m[0] == RECOVERED_NAME} if got else set()
                if got is not None and (
                    got.messages - original.messages
                    or not set(got.metadata) - told <= set(original.metadata)
                    or not set(got.attachments) <= set(original.attachments)
                    or (outcome is RecoverOutcome.NOTHING_LOST and got != original)
                ):
                    counts["passed off"] += 1
            bad += counts["passed off"]
            print(f"{kind:<14} {damage:<9} {counts['NOTHING_LOST']:>12} {counts['SOME_LOST']:>9} "
                  f"{counts['NOTHING_READ']:>9} {counts['passed off']:>10}")  # fmt: skip
    print(f"damaged records passed off as good: {bad}")


if __name__ == "__main__":
    main()
