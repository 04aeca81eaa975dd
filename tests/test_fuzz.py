"""Hypothesis over every input parser: only the project's one-line errors, never a traceback.

A few hundred inputs per target here; ``scripts/fuzz.py`` runs 10,000 each and prints counts.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, given, settings

from tests.fuzz_targets import TARGETS

_HANG_S = 20  # one input taking this long is a hang, not slowness


@pytest.fixture
def no_hang() -> Iterator[None]:
    def hung(*_: object) -> None:
        raise AssertionError(f"one input ran over {_HANG_S} s: a hang")

    previous = signal.signal(signal.SIGALRM, hung)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_fuzzed_inputs_give_only_one_line_project_errors(name: str, no_hang: None) -> None:
    strategy, target = TARGETS[name]

    @settings(
        max_examples=200,
        deadline=None,
        derandomize=True,  # seeded: the same inputs every run
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(strategy())
    def run(case: object) -> None:
        signal.alarm(_HANG_S)
        target(case)
        signal.alarm(0)

    run()
