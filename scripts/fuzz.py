"""Fuzz every input parser with hypothesis and print what each input gave.

Usage: python scripts/fuzz.py [--examples 10000] [--target NAME]

Counts per target: inputs run, outcomes (ok or the project's one-line error class),
tracebacks (any other exception: a bug) and the slowest input. Seeded (derandomized).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
import traceback
from collections import Counter
from pathlib import Path

from hypothesis import HealthCheck, given, settings

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.fuzz_targets import TARGETS

HANG_S = 20


def _hung(*_: object) -> None:
    raise TimeoutError(f"over {HANG_S} s")


def run_target(name: str, examples: int) -> tuple[Counter[str], list[str], float, float]:
    """Run ``examples`` inputs; return outcomes, the first tracebacks, slowest and total s."""
    strategy, target = TARGETS[name]
    outcomes: Counter[str] = Counter()
    bugs: list[str] = []
    slowest = 0.0
    started = time.perf_counter()

    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(strategy())
    def run(case: object) -> None:
        nonlocal slowest
        t0 = time.perf_counter()
        signal.alarm(HANG_S)
        try:
            outcomes[target(case)] += 1
        except TimeoutError:
            outcomes["HANG"] += 1
            bugs.append(f"hang on {case!r:.200}")
        except Exception as err:  # every other exception is a bug to report, not to stop on
            outcomes[f"TRACEBACK {type(err).__name__}"] += 1
            if len(bugs) < 5:
                bugs.append(f"{case!r:.200}\n{traceback.format_exc()}")
        finally:
            signal.alarm(0)
        slowest = max(slowest, time.perf_counter() - t0)

    signal.signal(signal.SIGALRM, _hung)
    run()
    return outcomes, bugs, slowest, time.perf_counter() - started


def main() -> None:
    """Run every target (or one) and print a line each, then any tracebacks."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=10_000)
    parser.add_argument("--target", choices=sorted(TARGETS))
    args = parser.parse_args()
    total_bugs = 0
    for name in [args.target] if args.target else list(TARGETS):
        outcomes, bugs, slowest, seconds = run_target(name, args.examples)
        n = sum(outcomes.values())
        detail = ", ".join(f"{k} {v}" for k, v in outcomes.most_common())
        print(f"{name}: {n} inputs in {seconds:.0f} s (slowest {slowest * 1000:.0f} ms): {detail}",
              flush=True)  # fmt: skip
        for bug in bugs:
            print("  BUG:", bug.replace("\n", "\n    "))
        total_bugs += sum(v for k, v in outcomes.items() if k.startswith(("TRACEBACK", "HANG")))
    print(f"tracebacks and hangs: {total_bugs}")
    sys.exit(1 if total_bugs else 0)


if __name__ == "__main__":
    main()
