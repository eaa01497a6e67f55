"""Change and faults: idleness before, during and after a timed change, and the recovery time, per strategy.

Situations (generated ``--layout``, default 25 targets / 5 UAVs at 25 m/s on the default terrain, one
layout per seed), the change at ``--at`` simulated seconds:

* ``lose a UAV``    u-5 leaves the team (``{"at_s": t, "remove": "u-5"}``);
* ``add 5 targets`` five new targets appear;
* ``zone appears``  a no-flight zone of 1.2 km radius appears in the middle of the area;
* ``add a UAV``     a sixth UAV (same speed) joins in the middle;
* ``remove 5 targets`` five targets (seeded) disappear;
* ``priorities change`` under ``learning.objective: weighted``, five neighbouring targets (a seeded one and its
  four nearest) rise from priority 1 to :data:`RAISED` (one event per target, ``{"at_s": t, "add": <the target
  with its new priority>}``).

Arms: ``qlearning`` is the learner with ``learner: planned`` (it re-plans from its current plan and keeps its
learned values), ``cyclic`` re-plans its tour, ``reactive`` just goes on (``teams``, ``teams_learned``,
``partition`` … may be added with ``--strategies``).

Measurement. The ledger's exact ∫I dt is sampled every ``--step`` s; the average idleness per target (P/2
convention) *at* time t is its mean over the window of ``--window`` s centred on t (the resolution of a
recovery time is ± half a window; at 500 s a steady plan's windowed figure stays within 2.8 % of its mean
on these layouts, inside the 5 % band). Per run: *before* (the mean over the window before the change),
*during* (the worst window after it), *after* (the mean over the last quarter of the run). Under
``objective: weighted`` every figure is the weighted one instead, Σ_m w_m ∫I_m dt / Σ_m w_m per second, with
the priorities in force at each time (:class:`WeightedArea`). The reference
"best plan for the new situation" is the lowest of: every plan arm's steady figure (mean over the second
half) flown *fresh* on the changed world (the events applied at t = 0: ``qlearning``, ``teams``, ``cyclic``)
and every arm's *after* figure. *Recovery*: simulated seconds from the change until the windowed average
stays within 5 % of that reference (the first window centre after the last one above it). Against the
re-planned ``cyclic``: the ratio of recovery times (the must-show: ≤ 2) and whether ``qlearning`` recovers
faster than ``reactive``.

*Settles*: the same against the arm's own *after* figure (how long its transient lasts, also where
``cyclic`` never reaches the reference, e.g. mixed speeds).

Re-convergence of ``qlearning``, in simulated seconds after the change, against a fresh run on the changed
world from its start: *settled*, from when every UAV repeats its final cycle of targets to the end (read
from the visits: :func:`settled_s`); *converged*, when :meth:`Engine.converged` holds again (the pattern
tracker's proof, which at a change starts anew as in a fresh run: a periodic cycle found among the decisions
made since, then held for ``stable_decisions`` of them); *all UAVs stable*, every UAV's ``tracker.stable``. The
last line counts the runs whose *converged* comes later after the change than in the fresh run.

    python benchmarks/bench_dynamics.py [--seeds 3] [--seed-base 0] [--at 40000] [--horizon 100000] [--window 500] [--step 50]
        [--layout uniform_25x5] [--strategies qlearning,cyclic,reactive]
        [--situations "lose a UAV,priorities change"]
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from layouts import layout  # noqa: E402

from colmas_app.engine.engine import Engine, Visit  # noqa: E402
from colmas_app.policies.registry import make_policy  # noqa: E402
from colmas_app.scenario.model import Event, Scenario, Target, Uav, Zone  # noqa: E402
from colmas_app.terrain import default_terrain  # noqa: E402
from colmas_app.world.load import build_world  # noqa: E402

STRATEGIES = ("qlearning", "cyclic", "reactive")
FRESH = ("qlearning", "teams", "cyclic")
"""The plan arms flown fresh on the changed world for the reference."""
SITUATIONS = ("lose a UAV", "add 5 targets", "zone appears", "add a UAV", "remove 5 targets", "priorities change")
"""Every change the issue names (the default; ``--situations`` picks some)."""
TOLERANCE = 1.05
RAISED = 10.0
"""The priority the ``priorities change`` situation gives its five targets."""


def situation(name: str, seed: int, at_s: float, horizon_s: float, kind: str = "uniform_25x5") -> Scenario:
    base = layout(kind, seed, horizon_s=horizon_s)
    rng = np.random.default_rng([seed, 99])
    lon = [t.position[0] for t in base.targets]
    lat = [t.position[1] for t in base.targets]
    if name == "lose a UAV":
        events: tuple[Event, ...] = (Event(at_s=at_s, remove=base.uavs[-1].id),)
    elif name == "add a UAV":
        centre = (float(np.mean(lon)), float(np.mean(lat)))
        events = (Event(at_s=at_s, add=Uav("u-new", centre, speed_mps=base.uavs[0].speed_mps)),)
    elif name == "remove 5 targets":
        gone = rng.choice(len(base.targets), size=5, replace=False)
        events = tuple(Event(at_s=at_s, remove=base.targets[int(k)].id) for k in sorted(gone))
    elif name == "add 5 targets":
        events = tuple(Event(at_s=at_s, add=Target(f"new-{k}", (float(rng.uniform(min(lon), max(lon))),
                                                                 float(rng.uniform(min(lat), max(lat))))))
                       for k in range(5))
    elif name == "zone appears":
        centre = (float(np.mean(lon)), float(np.mean(lat)))
        events = (Event(at_s=at_s, add=Zone("nfz-new", "no_flight_zone", centre=centre, radius_m=1200.0)),)
    elif name == "priorities change":
        xy = np.array([lon, lat]).T * [85_000, 111_000]
        first = int(rng.integers(len(base.targets)))
        raised = np.argsort(np.hypot(*(xy - xy[first]).T))[:5]
        events = tuple(Event(at_s=at_s, add=replace(base.targets[int(k)], priority=RAISED)) for k in sorted(raised))
    else:
        raise SystemExit(f"unknown situation {name!r}: choose among {', '.join(SITUATIONS)}")
    # targets inside the new zone's radius would be unreachable: keep them out of the way
    targets = base.targets
    if name == "zone appears":
        c = np.array([np.mean(lon), np.mean(lat)])
        targets = tuple(t for t in targets if np.hypot(*((np.array(t.position) - c) * [85_000, 111_000])) > 1500)
    objective = "weighted" if name == "priorities change" else base.settings.learning.objective
    settings = replace(base.settings, events=events,
                       learning=replace(base.settings.learning, learner="planned", objective=objective))
    return replace(base, targets=targets, settings=settings)


def changed(scenario: Scenario) -> Scenario:
    """The world after every timed event of ``scenario``, from t = 0 (what a fresh re-plan is measured on)."""
    for ev in scenario.settings.events:
        scenario = scenario.with_event(ev)
    return replace(scenario, settings=replace(scenario.settings, events=()))


def windowed(samples: list[tuple[float, float, int]], window_s: float, *, centred: bool = False) -> np.ndarray:
    """(K, 2): time, average idleness per target over the window ending there (``centred``: centred on it).

    ``samples`` are (time, ∫I dt up to it, number of targets then), evenly spaced."""
    t = np.array([s[0] for s in samples])
    area = np.array([s[1] for s in samples])
    count = np.array([s[2] for s in samples])
    out = []
    for k in range(len(t)):
        j = int(np.searchsorted(t, t[k] - window_s - 1e-6))
        if t[k] - t[j] < window_s * 0.999:
            continue
        out.append((t[k] - window_s / 2 if centred else t[k], (area[k] - area[j]) / (window_s * max(count[k], 1))))
    return np.array(out)


def recovery_s(series: np.ndarray, at_s: float, reference: float) -> float:
    """Seconds from ``at_s`` until ``series`` (time, value) stays within 5 % of ``reference``; inf if it ends above."""
    t, y = series[:, 0], series[:, 1]
    bad = np.flatnonzero((t > at_s) & (y > TOLERANCE * reference))
    if not bad.size:
        return 0.0
    if bad[-1] == len(t) - 1:
        return math.inf
    return float(t[bad[-1] + 1] - at_s)


def settled_s(visits: list[tuple[float, str, str]], since_s: float) -> float:
    """The time from which every UAV visiting since ``since_s`` repeats its final cycle of targets to the end
    (inf: one whose visits do not end on three repeats of a cycle).

    ``visits`` are (time, UAV, target). A UAV's final cycle is the shortest period p whose last 3p visits
    repeat; its settling time is its first visit from which every visit equals the one p before it."""
    out = since_s
    for uav in sorted({u for t, u, _ in visits if t >= since_s}):
        times = [t for t, u, _ in visits if u == uav and t >= since_s]
        seq = [x for t, u, x in visits if u == uav and t >= since_s]
        n = len(seq)
        period = next((p for p in range(1, n // 3 + 1) if all(seq[i] == seq[i - p] for i in range(n - 2 * p, n))), 0)
        if not period:
            return math.inf
        i = n - 1
        while i - period >= 0 and seq[i] == seq[i - period]:
            i -= 1
        out = max(out, times[max(0, i - period + 1)])
    return out


class WeightedArea:
    """The exact ∫ Σ_m w_m(t) I_m(t) / Σ_m w_m(t) dt of a run (the weighted objective's running area), from its
    visits (:meth:`visit`, the engine's ``on_visit``) and the priorities read at each sample (:meth:`sample`).

    The priorities (and the set of targets) read at a sample hold until the next one, so every timed event
    must fall on a sample time (``run`` samples at the change); a target first seen at a sample appeared then."""

    def __init__(self) -> None:
        self.last: dict[str, float] = {}
        self.area: dict[str, float] = {}
        """Each target's ∫I dt up to its latest visit."""
        self.weights: dict[str, float] = {}
        self.total = 0.0
        self.prev: dict[str, float] = {}

    def visit(self, time_s: float, target: str) -> None:
        if target in self.last:
            self.area[target] += (time_s - self.last[target]) ** 2 / 2
            self.last[target] = time_s

    def _to(self, t_s: float, target: str) -> float:
        return self.area[target] + (t_s - self.last[target]) ** 2 / 2

    def sample(self, t_s: float, priority: dict[str, float]) -> float:
        """The running area at ``t_s`` (the weights since the previous sample applied), then the priorities
        from now on."""
        if self.weights:
            now = {m: self._to(t_s, m) for m in self.weights}
            self.total += sum(w * (now[m] - self.prev[m]) for m, w in self.weights.items()) / sum(self.weights.values())
        for m in priority:
            if m not in self.last:
                self.last[m], self.area[m] = t_s, 0.0
        self.weights = dict(priority)
        self.prev = {m: self._to(t_s, m) for m in priority}
        return self.total


@dataclass
class Run:
    samples: list[tuple[float, float, int]]
    settled_s: float
    """From when every UAV repeats its final cycle (:func:`settled_s`)."""
    converged_s: float
    """First sampled time after ``since_s`` at which :meth:`Engine.converged` held (inf: never)."""
    stable_s: float
    """First sampled time after ``since_s`` at which every UAV's pattern was stable with ``stable_decisions``
    decisions made since then (inf: never)."""


def _priorities(engine: Engine) -> dict[str, float]:
    """The priority of every target that exists now (1 when it has none)."""
    return {m: engine.ctx.priority.get(m, 1.0) for m in engine.ctx.target_ids}


def run(scenario: Scenario, strategy: str, seed: int, horizon_s: float, step_s: float, since_s: float = 0.0) -> Run:
    """Fly ``strategy`` to ``horizon_s``, sampling the ledger every ``step_s`` (and at ``since_s``)."""
    visits: list[tuple[float, str, str]] = []
    weighted = WeightedArea() if scenario.settings.learning.objective == "weighted" else None

    def on_visit(v: Visit) -> None:
        visits.append((v.time_s, v.uav, v.target))
        if weighted is not None:
            weighted.visit(v.time_s, v.target)

    engine = Engine(build_world(scenario, default_terrain(), check=False),
                    make_policy(strategy, scenario.settings.learning), seed=seed, on_visit=on_visit)
    if weighted is not None:
        weighted.sample(0.0, _priorities(engine))
    need = scenario.settings.learning.stable_decisions
    times = sorted({*np.arange(step_s, horizon_s + step_s / 2, step_s).tolist(), since_s} - {0.0})
    samples = []
    converged_s = stable_s = math.inf
    counted: dict[str, int] = {}
    for t in times:
        engine.run(t)
        if weighted is not None:  # ∫ weighted mean idleness: per second already (one "target")
            samples.append((t, weighted.sample(t, _priorities(engine)), 1))
        else:
            samples.append((t, engine.ledger.integral(t), len(engine.space.target_ids)))
        if t == since_s:
            counted = {u: engine.tracker.decisions(u) for u in engine.space.uavs}
        if t > since_s and not math.isfinite(converged_s) and engine.converged():
            converged_s = t
        if t > since_s and not math.isfinite(stable_s) and all(
                engine.tracker.stable(u) and engine.tracker.decisions(u) - counted.get(u, 0) >= need
                for u in engine.space.uavs):
            stable_s = t
    return Run(samples, settled_s(visits, since_s), converged_s, stable_s)


def _s(x: float) -> str:
    return "never" if not math.isfinite(x) else f"{x:,.0f}"


def _ratio(x: float, cyclic: float) -> str:
    if not math.isfinite(cyclic):
        return "cyclic never"
    if not math.isfinite(x):
        return "∞"
    if cyclic == 0:
        return "—" if x == 0 else "∞ (cyclic 0)"
    return f"{x / cyclic:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--seed-base", type=int, default=0, help="seeds are seed-base .. seed-base + seeds - 1")
    ap.add_argument("--at", type=float, default=40_000.0)
    ap.add_argument("--horizon", type=float, default=100_000.0)
    ap.add_argument("--window", type=float, default=500.0)
    ap.add_argument("--step", type=float, default=50.0)
    ap.add_argument("--layout", default="uniform_25x5", help="a benchmarks/layouts.py kind with ≥ 2 UAVs")
    ap.add_argument("--situations", default=",".join(SITUATIONS))
    ap.add_argument("--strategies", default=",".join(STRATEGIES), help="comma-separated (default: %(default)s)")
    args = ap.parse_args()
    strategies = [s.strip() for s in args.strategies.split(",") if s.strip()]
    for need in ("qlearning", "cyclic"):
        if need not in strategies:
            strategies.insert(0, need)
    at, step, window = args.at, args.step, args.window
    print(f"{args.layout}, change at {at:,.0f} s, horizon {args.horizon:,.0f} s, window {window:,.0f} s centred, "
          f"step {step:,.0f} s; average idleness per target [s] (priorities change: weighted by priority); "
          "recovery [s] to within 5 % of the reference")
    print("| situation | seed | reference | strategy | before | during (worst) | after | recovery [s] | ÷ cyclic "
          "| settles [s] |")
    print("|---|---:|---:|---|---:|---:|---:|---:|---:|---:|")
    tally: dict[str, list[tuple[bool, bool]]] = {}
    notes = []
    proofs: list[tuple[float, float]] = []
    swings: list[str] = []
    """Fresh plans at the reference (within 5 % of it) whose steady half has a window above the 5 % band around its
    mean: there the window is too short to tell recovery from the plan's own swing (e.g. weighted idleness where a
    few heavy targets dominate)."""
    """Per run: (converged after the change [s after it], converged in the fresh run [s])."""
    for name in [s.strip() for s in args.situations.split(",") if s.strip()]:
        for seed in range(args.seed_base, args.seed_base + args.seeds):
            sc = situation(name, seed, at, args.horizon, args.layout)
            runs = {s: run(sc, s, seed, args.horizon, step, since_s=at) for s in strategies}
            series = {s: windowed(r.samples, window, centred=True) for s, r in runs.items()}
            after = {s: float(v[v[:, 0] >= at + 0.75 * (args.horizon - at), 1].mean()) for s, v in series.items()}
            new = changed(sc)
            span = args.horizon - at
            fresh = {s: run(new, s, seed, span, step) for s in FRESH}
            halves = {s: v[v[:, 0] >= span / 2, 1]
                      for s, v in ((s, windowed(r.samples, window, centred=True)) for s, r in fresh.items())}
            steady = {s: float(y.mean()) for s, y in halves.items()}
            reference = min([*steady.values(), *after.values()])
            swings += [f"{name} seed {seed} fresh {s} {float(y.max() / y.mean()):.3f} ×" for s, y in halves.items()
                       if y.max() > TOLERANCE * y.mean() and steady[s] <= TOLERANCE * reference]
            rec = {s: recovery_s(v, at, reference) for s, v in series.items()}
            for s, v in series.items():
                t, y = v[:, 0], v[:, 1]
                before = float(y[np.searchsorted(t, at - window / 2) - 1])
                during = float(y[t > at].max())
                print(f"| {name} | {seed} | {reference:,.1f} | {s} | {before:,.1f} | {during:,.1f} | {after[s]:,.1f} | "
                      f"{_s(rec[s])} | {'' if s == 'cyclic' else _ratio(rec[s], rec['cyclic'])} | "
                      f"{_s(recovery_s(v, at, after[s]))} |", flush=True)
            q = rec["qlearning"]
            within = q <= 2 * rec["cyclic"]
            beats = "reactive" not in rec or q < rec["reactive"]
            tally.setdefault(name, []).append((within, beats))
            ql, qf = runs["qlearning"], fresh["qlearning"]
            proofs.append((ql.converged_s - at, qf.converged_s))
            notes.append(f"| {name} | {seed} | {_s(ql.settled_s - at)} | {_s(ql.converged_s - at)} | "
                         f"{_s(ql.stable_s - at)} | {_s(qf.settled_s)} | {_s(qf.converged_s)} | {_s(qf.stable_s)} | "
                         + " | ".join(f"{steady[s]:,.1f}" for s in FRESH) + " |")
    print("\nqlearning (planned) against the re-planned cyclic and the reactive baseline:")
    for name, marks in tally.items():
        print(f"- {name}: within 2 × cyclic's recovery in {sum(w for w, _ in marks)} of {len(marks)}, "
              f"faster than reactive in {sum(b for _, b in marks)} of {len(marks)}")
    print("\nRe-convergence of qlearning (planned) after the change [s after it], against a fresh run on the "
          "changed world [s from its start]; the fresh runs' steady figures [s]:")
    print("| situation | seed | settled | converged | all UAVs stable | fresh: settled | fresh: converged | "
          "fresh: all stable | " + " | ".join(f"fresh {s}" for s in FRESH) + " |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|" + "---:|" * len(FRESH))
    for line in notes:
        print(line)
    print("\n" + converged_tally(proofs))
    if swings:
        print(f"WARNING: steady fresh plans whose {window:,.0f} s windows leave the 5 % band (largest ÷ mean): "
              f"{'; '.join(swings)}. Recovery against them mixes in the plan's own swing: measure with a longer --window")


def converged_tally(proofs: list[tuple[float, float]]) -> str:
    """One line: in how many runs :meth:`Engine.converged` came later after the change than in the fresh run,
    the largest lateness, and the ratios (after ÷ fresh)."""
    done = [(a, f) for a, f in proofs if math.isfinite(a) and math.isfinite(f)]
    late = [a - f for a, f in done if a > f]
    ratios = sorted(a / f for a, f in done if f > 0)
    if not ratios:
        return f"converged: {len(done)} of {len(proofs)} runs converged both after the change and fresh"
    return (f"converged after the change later than the fresh run in {len(late)} of {len(proofs)} runs"
            f"{f', by at most {max(late):,.0f} s' if late else ''}; after ÷ fresh: median {np.median(ratios):.2f}, "
            f"range {ratios[0]:.2f}–{ratios[-1]:.2f}; never converged: {len(proofs) - len(done)}")


if __name__ == "__main__":
    main()
