"""COLMAS Studio: multi-UAV patrol planning over real terrain.

``import colmas_app as colmas`` gives the public API, imported on first use so that importing the
package stays cheap: :func:`open_scenario` (a scenario file → scenario and world), :class:`Engine`
(the run loop as an environment), :func:`drive` (a policy answering its decision points),
:class:`EngineSettings`, :func:`make_policy` (the learner or a baseline by name), :class:`PatrolEnv`
(the PettingZoo environment; extra ``rl``) and the metric
functions of visit histories (:class:`IdlenessLedger`, :func:`idleness_series`, :func:`extract_cycle`,
:func:`evaluate_cyclic_plans`, :func:`cycle_schedule`).

The core (scenario, terrain, world, policies, evaluation, engine, export, graphs) never imports
viser; only :mod:`colmas_app.viewer` does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from colmas_app.lazy import lazy_attributes

if TYPE_CHECKING:
    from colmas_app.engine.engine import Engine, drive
    from colmas_app.engine.space import EngineSettings
    from colmas_app.env.patrol import PatrolEnv
    from colmas_app.evaluation.idleness import IdlenessLedger, IdlenessSummary, idleness_series
    from colmas_app.evaluation.patterns import cycle_schedule, evaluate_cyclic_plans, extract_cycle
    from colmas_app.policies.registry import make_policy
    from colmas_app.world.load import open_scenario

__version__ = "0.1.0"

_LAZY = {
    "open_scenario": "colmas_app.world.load",
    "Engine": "colmas_app.engine.engine",
    "drive": "colmas_app.engine.engine",
    "EngineSettings": "colmas_app.engine.space",
    "make_policy": "colmas_app.policies.registry",
    "PatrolEnv": "colmas_app.env.patrol",
    "IdlenessLedger": "colmas_app.evaluation.idleness",
    "IdlenessSummary": "colmas_app.evaluation.idleness",
    "idleness_series": "colmas_app.evaluation.idleness",
    "extract_cycle": "colmas_app.evaluation.patterns",
    "evaluate_cyclic_plans": "colmas_app.evaluation.patterns",
    "cycle_schedule": "colmas_app.evaluation.patterns",
}

__all__ = [
    "Engine",
    "EngineSettings",
    "IdlenessLedger",
    "IdlenessSummary",
    "PatrolEnv",
    "__version__",
    "cycle_schedule",
    "drive",
    "evaluate_cyclic_plans",
    "extract_cycle",
    "idleness_series",
    "make_policy",
    "open_scenario",
]


__getattr__ = lazy_attributes(__name__, _LAZY)


def __dir__() -> list[str]:
    return sorted(__all__)
