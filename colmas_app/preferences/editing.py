"""Editing drawn patrols: take a set of cyclic patterns as the expert, then reorder and reassign targets.

The editor's Preferences tab keeps the expert being drawn as UAV → closed walk of target ids
(:data:`Walks`). These functions are its editing operations, each returning new walks (the input is
never changed) or raising :class:`EditError` with a message for the status line:

* :func:`take_patterns`: patterns (a live run's, or a plan's) as the walks, with every target no
  pattern visits inserted where it adds the least length (a learner's patterns may miss some);
* :func:`shift`: move a target one stop earlier or later in its UAV's cycle (the cycle is closed, so
  moving the first stop earlier puts it last);
* :func:`reassign`: move a target from the UAV that visits it to another UAV's walk, inserted where
  it adds the least length (then :func:`shift` places it exactly);
* :func:`owner`: which UAV's walk holds a target.

Lengths are straight-line distances between the targets' local positions [m] (``xy``): enough to
choose an insertion point, which the user can then change. A walk never drops below two targets
(one target is a UAV hovering, which no planner proposes).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from colmas_app.errors import ColmasError
from colmas_app.experiments.plans import cover_targets

__all__ = ["EditError", "Walks", "owner", "reassign", "shift", "take_patterns"]

Walks = dict[str, list[str]]
"""UAV id → its closed walk of target ids, as drawn."""


class EditError(ColmasError):
    """An edit that cannot be made (the message says why and what to do)."""


def _costs(xy: Mapping[str, tuple[float, float]]) -> tuple[list[str], np.ndarray]:
    ids = list(xy)
    p = np.array([xy[t] for t in ids], dtype=float).reshape(-1, 2)
    return ids, np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))


def take_patterns(patterns: Mapping[str, Sequence[str]], xy: Mapping[str, tuple[float, float]]
                  ) -> tuple[Walks, list[str]]:
    """(walks, targets inserted): ``patterns`` of known UAVs restricted to the targets of ``xy`` (local
    positions [m]), every missing target inserted where it adds the least length."""
    ids, cost = _costs(xy)
    walks = {u: [t for t in w if t in xy] for u, w in patterns.items()}
    walks = {u: w for u, w in walks.items() if w}
    if not walks:
        raise EditError("there are no patterns to take yet: run the simulation until the UAVs repeat their "
                        "tours, or plan with the weights first")
    before = {t for w in walks.values() for t in w}
    covered = cover_targets(walks, cost, ids)
    return covered, [t for t in ids if t not in before and any(t in w for w in covered.values())]


def owner(walks: Mapping[str, Sequence[str]], target: str) -> str:
    """The UAV whose walk holds ``target`` (the first one, when several share it)."""
    for u, w in walks.items():
        if target in w:
            return u
    raise EditError(f"{target} is in no drawn patrol: take the current patterns or draw one first")


def shift(walks: Mapping[str, Sequence[str]], target: str, steps: int) -> Walks:
    """The walks with ``target`` moved ``steps`` stops later (negative: earlier) in its UAV's cycle."""
    out = {u: list(w) for u, w in walks.items()}
    walk = out[owner(walks, target)]
    if len(walk) < 3:
        raise EditError(f"a cycle of {len(walk)} stops has only one order: nothing to move")
    i, step = walk.index(target), 1 if steps > 0 else -1
    for _ in range(abs(steps)):  # swap with the neighbour, around the closed cycle
        j = (i + step) % len(walk)
        walk[i], walk[j] = walk[j], walk[i]
        i = j
    return out


def reassign(walks: Mapping[str, Sequence[str]], target: str, to_uav: str,
             xy: Mapping[str, tuple[float, float]]) -> Walks:
    """The walks with ``target`` taken out of every walk and put into ``to_uav``'s at its cheapest place."""
    source = owner(walks, target)
    if source == to_uav:
        raise EditError(f"{target} already belongs to {to_uav}: choose another UAV to move it to")
    out = {u: [t for t in w if t != target] for u, w in walks.items()}
    emptied = [u for u, w in out.items() if u != to_uav and target in walks[u] and len(w) < 2]
    if emptied:
        raise EditError(f"{', '.join(emptied)} would keep fewer than two targets: move another target to it "
                        "first, or redraw its patrol")
    dest = out.setdefault(to_uav, [])
    if len(dest) < 2:
        dest.append(target)
        return out
    p = np.array([xy[t] for t in dest], dtype=float)
    q = np.asarray(xy[target], dtype=float)
    nxt = np.roll(p, -1, axis=0)
    extra = np.hypot(*(p - q).T) + np.hypot(*(nxt - q).T) - np.hypot(*(nxt - p).T)
    dest.insert(int(np.argmin(extra)) + 1, target)
    return out
