"""Inverse RL from one expert solution: weights under which the expert beats the project's alternatives.

The objective of a solution is w·φ (φ its normalised features, lower is better), so "the expert is
optimal" means w·(φⱼ − φ_E) ≥ 0 for every alternative j. Two fits of w over a candidate set:

* ``maxmargin`` (Abbeel & Ng 2004, max-margin form): the linear programme max t subject to
  w·(φⱼ − φ_E) ≥ t, Σw = 1, w ≥ 0 (:func:`scipy.optimize.linprog`, HiGHS). It lands on a vertex:
  sparse weights, often extreme.
* ``mmp`` (maximum-margin planning, Ratliff et al. 2006, with a prior): the quadratic programme
  min ½‖w − w₀‖² + C Σ ξⱼ² where ξⱼ = max(0, μ·Δⱼ − w·(φⱼ − φ_E)), w ≥ 0, Δⱼ = ‖φⱼ − φ_E‖₁
  (a solution far from the expert must lose by more; squared hinge) and w₀ the default weights (what
  the user had), each feature measured in units of its spread over the candidates. Solved with
  :func:`scipy.optimize.minimize` (L-BFGS-B). The weights move from the defaults only as far as the
  expert demands.

Both run inside constraint generation (Ratliff's loop): fit w on the candidates, plan under w with the
weighted planner (seeded with the expert, so it can only do better), and add the plan to the candidates
when it beats the expert under w; stop when it does not, or after ``iterations``. The weights are
returned scaled to sum 1 (the default weights already do).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.optimize import linprog, minimize

from colmas_app.evaluation.features import FEATURE_NAMES, weight_vector
from colmas_app.preferences.candidates import Candidate, PreferenceContext, generate, unique
from colmas_app.preferences.expert import Expert
from colmas_app.scenario.model import PreferenceSettings

__all__ = ["FitMethod", "LearnResult", "fit_weights", "learn_preferences", "MARGIN_PER_LOSS", "SLACK_COST"]

FitMethod = Literal["mmp", "maxmargin"]
MARGIN_PER_LOSS = 0.5
"""μ: the required margin per unit of L1 feature distance in ``mmp``."""
SLACK_COST = 100.0
"""C: the price of a violated margin in ``mmp``."""
NEIGHBOURS = 150
"""How many solutions one move away from the expert join the candidates (its local optimality)."""
_TOL = 1e-7


@dataclass
class LearnResult:
    """What :func:`learn_preferences` found."""

    weights: np.ndarray
    """Recovered weights (order of FEATURE_NAMES), summing to 1."""
    expert: Candidate
    candidates: list[Candidate]
    iterations: int
    wall_s: float
    cpu_s: float
    """Process CPU time of the learning [s] (the wall time includes waiting for a shared CPU)."""
    method: str
    history: list[str] = field(default_factory=list)

    @property
    def margin(self) -> float:
        """min over candidates of w·(φⱼ − φ_E): ≥ 0 when the expert is optimal among them."""
        gaps = [float(self.weights @ (c.phi - self.expert.phi)) for c in self.candidates]
        return min(gaps) if gaps else 0.0

    def ranking(self) -> list[tuple[str, float]]:
        """Every candidate and the expert by objective under the recovered weights, best first."""
        rows = [(c.name, float(self.weights @ c.phi)) for c in [self.expert, *self.candidates]]
        return sorted(rows, key=lambda r: r[1])


def fit_weights(expert_phi: np.ndarray, others: Sequence[np.ndarray], *, method: FitMethod = "mmp",
                prior: np.ndarray | None = None) -> np.ndarray:
    """Weights (summing to 1) under which ``expert_phi`` beats ``others`` (see the module docstring)."""
    f = len(expert_phi)
    w0 = prior if prior is not None else weight_vector(PreferenceSettings())
    diffs = np.array([o - expert_phi for o in others], dtype=float).reshape(-1, f)
    # rows of equal features are ties, not preferences: they constrain nothing
    diffs = diffs[np.isfinite(diffs).all(axis=1) & (np.abs(diffs).sum(axis=1) > 1e-9)]
    if diffs.shape[0] == 0:
        return w0 / w0.sum()
    if method == "maxmargin":
        j = diffs.shape[0]
        rows = diffs / np.maximum(np.linalg.norm(diffs, axis=1, keepdims=True), 1e-12)
        res = linprog(c=np.r_[np.zeros(f), -1.0], A_ub=np.c_[-rows, np.ones(j)], b_ub=np.zeros(j),
                      A_eq=np.r_[np.ones(f), 0.0][None, :], b_eq=[1.0],
                      bounds=[(0.0, None)] * f + [(None, None)], method="highs")
        w = res.x[:f] if res.success else w0
    else:
        # each feature in units of its spread over the candidates, so a weight costs the same on every feature
        spread = np.abs(diffs).mean(axis=0)
        scale = np.where(spread > 1e-9, spread, 1.0)
        w = _mmp(diffs / scale, w0 * scale) / scale
    w = np.clip(w, 0.0, None)
    return w / w.sum() if w.sum() > 0 else w0 / w0.sum()


def _mmp(diffs: np.ndarray, w0: np.ndarray) -> np.ndarray:
    """min ½‖w − w₀‖² + C·Σ max(0, μΔⱼ − w·dⱼ)² over w ≥ 0 (squared hinge: smooth, so L-BFGS-B solves it)."""
    need = MARGIN_PER_LOSS * np.abs(diffs).sum(axis=1)

    def cost(w: np.ndarray) -> tuple[float, np.ndarray]:
        short = np.maximum(need - diffs @ w, 0.0)
        value = 0.5 * float(np.sum((w - w0) ** 2)) + SLACK_COST * float(np.sum(short ** 2))
        return value, (w - w0) - 2.0 * SLACK_COST * (diffs.T @ short)

    res = minimize(cost, w0, jac=True, bounds=[(0.0, None)] * len(w0), method="L-BFGS-B",
                   options={"maxiter": 2000, "ftol": 1e-12, "gtol": 1e-9})
    return np.asarray(res.x)


def learn_preferences(ctx: PreferenceContext, expert: Expert, *, method: FitMethod = "mmp",
                      candidates: Sequence[Candidate] | None = None, iterations: int = 8,
                      neighbours: int = NEIGHBOURS, seed: int = 0) -> LearnResult:
    """Recover weights from one expert solution on ``ctx``'s world (constraint generation, see above)."""
    t0, c0 = time.perf_counter(), time.process_time()
    exp = ctx.candidate("expert", expert.cycles)
    pool = unique(list(candidates) if candidates is not None else generate(ctx, seed=seed))
    pool = [c for c in pool if c.cycles != exp.cycles]
    pool += [ctx.candidate("one move from the expert", n)
             for n in ctx.planner.neighbours(exp.cycles, limit=neighbours, seed=seed)]
    history: list[str] = []
    w = fit_weights(exp.phi, [c.phi for c in pool], method=method)
    done = 0
    for done in range(1, iterations + 1):
        plan = ctx.plan(w, name=f"planned at iteration {done}", seeds=[exp.cycles], seed=seed)
        gap = float(w @ (plan.phi - exp.phi))
        history.append(f"iteration {done}: planner under w reaches {gap:+.4f} against the expert")
        if gap >= -_TOL or plan.cycles == exp.cycles or any(plan.cycles == c.cycles for c in pool):
            break
        pool.append(plan)
        w = fit_weights(exp.phi, [c.phi for c in pool], method=method)
    return LearnResult(w, exp, pool, done, time.perf_counter() - t0, time.process_time() - c0, method, history)


def describe(weights: np.ndarray) -> dict[str, float]:
    return {n: round(float(v), 4) for n, v in zip(FEATURE_NAMES, weights, strict=True)}
