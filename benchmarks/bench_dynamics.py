"""Change and faults: idleness before, during and after a timed change, and the recovery time, per strategy.

Situations (25 targets, 5 UAVs at 25 m/s, generated on the default terrain, ``--seeds`` layouts), the change at
``--at`` simulated seconds:

* ``lose a UAV``    u-5 leaves the team (``{"at_s": t, "remove": "u-5"}``);
* ``add 5 targets`` five new targets appear;
* ``zone appears``  a no-flight zone of 1.2 km radius appears in the middle of the area.

Figures, average idleness per target (P/2 convention) over a sliding window of ``--window`` s:
*before* (the window ending at the change), *during* (the worst window after it), *after* (the last window),
and *recovery*: the simulated seconds from the change until the windowed average stays within 5 % of the
best *after* figure of all strategies (the best plan found for the new situation). ``qlearning`` is the
default learner (``planned``: it re-plans from its current plan and keeps its learned values); ``teams`` re-plans from
its current plan; ``teams_learned`` re-plans and re-runs its trials; ``cyclic`` re-plans its tour; the
``reactive`` agent just goes on.

    python benchmarks/bench_dynamics.py [--seeds 2] [--at 40000] [--horizon 120000] [--window 4000]
        [--strategies qlearning,teams,teams_learned,cyclic,reactive]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from layouts import layout  # noqa: E402

from colmas_app.engine.engine import Engine  # noqa: E402
from colmas_app.policies.registry import make_policy  # noqa: E402
from colmas_app.scenario.model import Event, Scenario, Target, Zone  # noqa: E402
from colmas_app.terrain import default_terrain  # noqa: E402
from colmas_app.world.load import build_world  # noqa: E402

STRATEGIES = ("qlearning", "teams", "teams_learned", "cyclic", "reactive")
TOLERANCE = 1.05


def situation(name: str, seed: int, at_s: float, horizon_s: float) -> Scenario:
    base = layout("uniform_25x5", seed, horizon_s=horizon_s)
    rng = np.random.default_rng([seed, 99])
    lon = [t.position[0] for t in base.targets]
    lat = [t.position[1] for t in base.targets]
    if name == "lose a UAV":
        events: tuple[Event, ...] = (Event(at_s=at_s, remove="u-5"),)
    elif name == "add 5 targets":
        events = tuple(Event(at_s=at_s, add=Target(f"new-{k}", (float(rng.uniform(min(lon), max(lon))),
                                                                 float(rng.uniform(min(lat), max(lat))))))
                       for k in range(5))
    else:
        centre = (float(np.mean(lon)), float(np.mean(lat)))
        events = (Event(at_s=at_s, add=Zone("nfz-new", "no_flight_zone", centre=centre, radius_m=1200.0)),)
    # targets inside the new zone's radius would be unreachable: keep them out of the way
    targets = base.targets
    if name == "zone appears":
        c = np.array([np.mean(lon), np.mean(lat)])
        targets = tuple(t for t in targets if np.hypot(*((np.array(t.position) - c) * [85_000, 111_000])) > 1500)
    return replace(base, targets=targets, settings=replace(base.settings, events=events))


def windowed(strategy_samples: list[tuple[float, float, int]], window_s: float) -> np.ndarray:
    """(K, 2): sample time, average idleness per target over the window ending there."""
    t = np.array([s[0] for s in strategy_samples])
    area = np.array([s[1] for s in strategy_samples])
    count = np.array([s[2] for s in strategy_samples])
    out = []
    for k in range(len(t)):
        j = int(np.searchsorted(t, t[k] - window_s))
        if t[k] - t[j] < window_s * 0.999:
            continue
        out.append((t[k], (area[k] - area[j]) / (window_s * max(count[k], 1))))
    return np.array(out)


def run(scenario: Scenario, strategy: str, seed: int, horizon_s: float, step_s: float) -> list[tuple[float, float, int]]:
    terrain = default_terrain()
    priority = {t.id: t.priority for t in scenario.targets}
    engine = Engine(build_world(scenario, terrain, check=False),
                    make_policy(strategy, scenario.settings.learning, priority), seed=seed)
    samples = []
    t = 0.0
    while t < horizon_s:
        t = min(horizon_s, t + step_s)
        engine.run(t)
        samples.append((t, engine.ledger.integral(t), len(engine.space.target_ids)))
    return samples


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--at", type=float, default=40_000.0)
    ap.add_argument("--horizon", type=float, default=120_000.0)
    ap.add_argument("--window", type=float, default=4_000.0)
    ap.add_argument("--strategies", default=",".join(STRATEGIES), help="comma-separated (default: %(default)s)")
    args = ap.parse_args()
    strategies = [s.strip() for s in args.strategies.split(",") if s.strip()]
    step = args.window / 8
    print(f"change at {args.at:,.0f} s, horizon {args.horizon:,.0f} s, window {args.window:,.0f} s; "
          "average idleness per target [s]; recovery [s] to within 5 % of the best 'after'")
    print("| situation | seed | strategy | before | during (worst) | after | recovery [s] |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for name in ("lose a UAV", "add 5 targets", "zone appears"):
        for seed in range(args.seeds):
            sc = situation(name, seed, args.at, args.horizon)
            series = {s: windowed(run(sc, s, seed, args.horizon, step), args.window) for s in strategies}
            best_after = min(float(v[-1, 1]) for v in series.values())
            for s, v in series.items():
                t, y = v[:, 0], v[:, 1]
                before = float(y[np.searchsorted(t, args.at) - 1])
                post = t > args.at
                during = float(y[post].max())
                bad = np.flatnonzero(post & (y > TOLERANCE * best_after))
                recovered = (float(t[bad[-1]]) - args.at + step) if bad.size else 0.0
                text = "not recovered" if bad.size and bad[-1] == len(t) - 1 else f"{recovered:,.0f}"
                print(f"| {name} | {seed} | {s} | {before:,.1f} | {during:,.1f} | {float(y[-1]):,.1f} | {text} |",
                      flush=True)


if __name__ == "__main__":
    main()
