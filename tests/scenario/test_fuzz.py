"""Fuzzing: 2 000 derandomized mutants of a valid scenario; each is refused with ScenarioError or runs."""

from __future__ import annotations

import signal
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

from hypothesis import HealthCheck, given, settings

from tests.scenario.fuzzing import Outcome, check, mutants

SEEN = Outcome()
CASE_LIMIT_S = 30
"""A mutant taking longer than this (validation plus a 2 000 s run) counts as a hang."""


@contextmanager
def alarm(seconds: int) -> Iterator[None]:
    def hang(signum, frame):  # type: ignore[no-untyped-def]
        raise AssertionError(f"a mutant took more than {seconds} s: a hang")

    previous = signal.signal(signal.SIGALRM, hang)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


FOLDER = tempfile.mkdtemp(prefix="colmas-fuzz-")


@settings(max_examples=2000, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(mutants())
def test_mutants_are_refused_or_run(data: bytes) -> None:
    with alarm(CASE_LIMIT_S):
        SEEN[check(data, FOLDER, run_s=400.0)] += 1


def test_the_fuzzer_reaches_both_outcomes() -> None:
    """The mutations are neither all harmless nor all fatal (runs after the property above)."""
    assert SEEN["refused"] > 100 and SEEN["ran"] > 100, SEEN
