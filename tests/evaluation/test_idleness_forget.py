"""Forgetting a ledger's early history keeps every later figure exact (the live run's bounded memory)."""

from __future__ import annotations

import numpy as np
import pytest

from colmas_app.evaluation.idleness import IdlenessLedger


def _ledger(seed: int) -> IdlenessLedger:
    rng = np.random.default_rng(seed)
    ledger = IdlenessLedger(["a", "b", "c"])
    t = 0.0
    for i in range(400):
        t += float(rng.uniform(0.0, 7.0))
        if i == 150:
            ledger.remove_target("c", t)
        elif i == 250:
            ledger.add_target("d", t)
        else:
            ledger.visit(str(rng.choice(["a", "b", "d"] if i > 250 else ["a", "b"])), t, str(rng.choice(["u", "v"])))
    return ledger


@pytest.mark.parametrize("cut", [0.0, 3.0, 500.0, 1100.0, 2000.0])
def test_figures_after_the_cut_are_unchanged(cut: float) -> None:
    full, trimmed = _ledger(1), _ledger(1)
    end = full.running()[0] + 10.0
    start = min(cut, full.running()[0])
    before = full.summary(end, steady_from_s=max(start, 0.5 * end))
    window = full.summary(end, steady_from_s=start).steady
    trimmed.forget_before(cut)
    assert trimmed.t0_s == start
    after = trimmed.summary(end, steady_from_s=max(start, 0.5 * end))
    assert after.steady == before.steady
    whole = after.__class__(**{**after.__dict__, "steady": None})
    assert whole == window
    for t in np.linspace(start, end, 37):
        assert trimmed.integral(t) == pytest.approx(full.integral(t), rel=1e-12)
        assert trimmed.global_idleness(t) == pytest.approx(full.global_idleness(t), rel=1e-12)
        for target in trimmed.target_ids:
            assert trimmed.idleness(target, t) == full.idleness(target, t)


def test_forgetting_shrinks_the_history_and_earlier_times_are_refused() -> None:
    ledger = _ledger(2)
    n = ledger.kept().events
    assert "c" in ledger.kept().targets
    ledger.forget_before(ledger.running()[0] - 50.0)
    assert ledger.kept().events < n // 10 and "c" not in ledger.kept().targets  # c was removed long before
    with pytest.raises(ValueError, match="before the history the ledger keeps"):
        ledger.idleness("a", 1.0)
