"""Frozen dataclasses of a scenario: what the user authored, in WGS84 lon/lat, before any simulation.

A scenario is one GeoJSON FeatureCollection (see :mod:`colmas_app.scenario.geojson_io`). Positions stay
in degrees here; the world converts them into the terrain's local metric frame. Changing a scenario
means building a new one (:meth:`Scenario.with_feature`, :meth:`Scenario.without`), so an editor's undo
stack is a list of scenarios.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any, Literal

__all__ = [
    "SCHEMA_VERSION",
    "PALETTE",
    "LonLat",
    "Motion",
    "Target",
    "Uav",
    "Zone",
    "Constraint",
    "Event",
    "TerrainSettings",
    "SimulationSettings",
    "ExplorationSettings",
    "LearningSettings",
    "PreferenceSettings",
    "PREFERENCE_WEIGHT_RANGE",
    "Settings",
    "Scenario",
    "Feature",
    "ZoneKind",
    "ConstraintKind",
    "MotionModel",
    "ExplorationRule",
    "LearnerDesign",
    "Navigation",
    "Strategy",
    "Objective",
]

SCHEMA_VERSION = 1
"""The version of the ``colmas`` member this code reads and writes."""

PALETTE = (
    "#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6", "#bfef45",
    "#469990", "#9a6324", "#800000", "#808000", "#000075", "#a9a9a9", "#ffe119", "#dcbeff",
)
"""Default UAV colours, in order (Sasha Trubetskoy's distinct colours)."""

LonLat = tuple[float, float]
MotionModel = Literal["static", "random_waypoint", "loop"]
ZoneKind = Literal["no_flight_zone", "danger_zone"]
ConstraintKind = Literal["desired_path", "no_flight_path", "no_flight_target"]
ExplorationRule = Literal["greedy", "epsilon_greedy", "softmax"]
LearnerDesign = Literal["colmas", "paper", "planned"]
Navigation = Literal["planner", "reactive"]
Strategy = Literal["qlearning", "teams", "teams_learned", "cyclic_paced", "partition_time", "cyclic", "partition", "nearest", "reactive", "hpcc", "random"]
"""Every strategy name (``colmas_app.policies.registry`` builds one policy per name, the learner first)."""
Objective = Literal["average", "worst", "weighted"]
"""What the team minimises: ``average`` idleness per target (the paper's Ī_T / M), ``worst`` (the longest
revisit gap of any target), ``weighted`` (idleness weighted by each target's ``priority``)."""


@dataclass(frozen=True)
class Motion:
    """How a target moves."""

    model: MotionModel = "static"
    """``static``; ``random_waypoint`` (picks uniform points inside ``area`` and drives to each at
    ``speed_mps``); ``loop`` (drives along the closed polyline ``path`` at ``speed_mps``)."""
    speed_mps: float = 0.0
    """Ground speed [m/s] for the moving models."""
    area: tuple[LonLat, ...] | None = None
    """Random-waypoint area as a polygon ring of lon/lat (without the closing point)."""
    area_radius_m: float | None = None
    """Random-waypoint area as a circle of this radius [m] around the target's start (when no ``area``)."""
    path: tuple[LonLat, ...] | None = None
    """Loop path (lon/lat); the target starts at its position and joins the path at its first point."""


@dataclass(frozen=True)
class Target:
    """A place to patrol."""

    id: str
    position: LonLat
    motion: Motion = field(default_factory=Motion)
    name: str = ""
    extra: dict[str, Any] = field(default_factory=dict, compare=True)
    """Other GeoJSON properties, kept as they were so a round trip loses nothing."""
    priority: float = 1.0
    """Weight of this target in the ``weighted`` objective (> 0; 1 = ordinary)."""


@dataclass(frozen=True)
class Uav:
    """A patrolling UAV."""

    id: str
    position: LonLat
    """Start point (lon, lat)."""
    speed_mps: float = 25.0
    """Constant airspeed [m/s]."""
    altitude_m: float | None = None
    """Flight altitude [m above mean sea level]; ``None`` takes the scenario's ``simulation.altitude_m``."""
    perception_radius_m: float = 1000.0
    """Radius [m] of the radial perception (paper §6: 1 km)."""
    colour: str = "#e6194b"
    name: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Zone:
    """A no-flight zone (hard obstacle) or a danger zone (allowed, crossings counted)."""

    id: str
    kind: ZoneKind
    centre: LonLat | None = None
    """Circle centre (lon, lat) when the zone is a circle."""
    radius_m: float | None = None
    """Circle radius [m]."""
    polygon: tuple[LonLat, ...] | None = None
    """Exterior ring (lon/lat, without the closing point) when the zone is a polygon."""
    name: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def is_circle(self) -> bool:
        return self.polygon is None


@dataclass(frozen=True)
class Constraint:
    """A per-UAV constraint of the paper's Figure 4."""

    id: str
    kind: ConstraintKind
    uav: str
    from_target: str | None = None
    """For ``desired_path`` / ``no_flight_path``: the initial target."""
    to_target: str | None = None
    """For ``desired_path`` / ``no_flight_path``: the final target."""
    target: str | None = None
    """For ``no_flight_target``: the target this UAV must never visit."""
    line: tuple[LonLat, ...] | None = None
    """The drawn arrow, as authored (kept for GIS display; the ids are what count)."""
    extra: dict[str, Any] = field(default_factory=dict)


Feature = Target | Uav | Zone | Constraint


@dataclass(frozen=True)
class Event:
    """A timed change of the scenario while the simulation runs (paper's Experiment 3)."""

    at_s: float
    """Simulated time [s] at which it happens."""
    add: Feature | None = None
    """A feature that appears (zone, target, ...)."""
    remove: str | None = None
    """Id of a feature that disappears."""
    move: tuple[str, LonLat] | None = None
    """(id, new lon/lat) of a target, UAV start or circular zone that jumps to a new place."""


@dataclass(frozen=True)
class TerrainSettings:
    dem: str | None = None
    """Path of a DEM GeoTIFF, relative to the scenario file; ``None`` = the embedded default terrain."""
    cell_m: float | None = None
    """Simulation raster cell [m]; ``None`` = the DEM's native resolution."""


@dataclass(frozen=True)
class SimulationSettings:
    seed: int = 0
    horizon_s: float = 200_000.0
    """Simulated time [s] of a headless run when neither ``--sim-time`` nor convergence decides."""
    altitude_m: float | None = None
    """Flight altitude [m AMSL]; ``None`` = 150 m above the highest terrain cell (clears every ridge)."""
    visit_radius_m: float = 50.0
    """A target counts as visited when a UAV comes this close [m]."""
    dt_s: float = 1.0
    """Step [s] used while targets move (otherwise the engine jumps from decision to decision)."""
    navigation: Navigation = "planner"
    """``planner``: exact shortest paths (A* on the tangent graph); ``reactive``: the paper's simple
    obstacle avoidance, falling back to the planner when it gets stuck."""
    warmup_fraction: float = 0.5
    """Fraction of the run treated as warm-up; steady-state metrics cover the rest."""


@dataclass(frozen=True)
class ExplorationSettings:
    rule: ExplorationRule = "softmax"
    temperature: float = 1.0
    """Softmax start temperature (rewards are normalised, so 1 means the same on every scenario)."""
    min_temperature: float = 0.02
    epsilon: float = 0.2
    """ε-greedy start probability."""
    min_epsilon: float = 0.0
    decay: float = 0.999
    """Per-decision multiplicative decay of the temperature / ε."""


@dataclass(frozen=True)
class LearningSettings:
    strategy: str = "qlearning"
    """Which policy runs: ``qlearning`` (the learner named by ``learner``), ``teams`` (the best team plan
    for ``objective``, the strongest planner: see the README) or a baseline name (``cyclic``, ``partition``,
    ...): one of :data:`Strategy` (checked by :mod:`colmas_app.scenario.validation`)."""
    learner: LearnerDesign = "planned"
    """``planned`` (default): a team plan as the prior (the weighted planner's under non-default
    ``preferences``), per-UAV tabular Q-learning on top (:mod:`colmas_app.policies.plan_learner`; it flies
    the plan where the plan's model holds and learns where it does not, docs/learning.md); ``colmas``:
    plan-free, richer state, reward = idleness of the target reached; ``paper``: the paper's state (last
    target) and team reward taken literally."""
    actions: int = 3
    """k: the learner chooses among the k nearest targets (paper §6: 3)."""
    alpha: float = 0.1
    gamma: float = 0.9
    initial_q: float = 1.0
    exploration: ExplorationSettings = field(default_factory=ExplorationSettings)
    pattern_window: int = 100
    """Patterns are extracted from each UAV's last this many actions (paper §4: 100), or from its last
    ⌈2.25 · M⌉ actions when there are M > 44 targets (a cycle through every target must fit twice;
    :func:`colmas_app.evaluation.patterns.pattern_window_for`)."""
    stable_decisions: int = 200
    """A run has converged when every UAV's pattern stayed the same for this many of its decisions."""
    objective: Objective = "average"
    """What every strategy optimises and ``compare`` ranks by (see :data:`Objective`)."""


PREFERENCE_WEIGHT_RANGE = (0.0, 100.0)
"""Allowed range of every ``colmas.preferences`` weight (dimensionless; the features are normalised)."""


@dataclass(frozen=True)
class PreferenceSettings:
    """Weights of the solution features in the planning objective (see :mod:`colmas_app.evaluation.features`).

    The objective is Σ weight × normalised feature (lower is better). The defaults (average idleness
    alone) reproduce the objective the learner and the planners had before preferences existed.
    """

    average_idleness: float = 1.0
    """Time-averaged idleness per target, ÷ the cyclic reference L/(2·n·v)."""
    weighted_idleness: float = 0.0
    """Priority-weighted (``properties.priority``) time-averaged idleness, ÷ the cyclic reference."""
    worst_idleness: float = 0.0
    """Longest time between two visits of any target, ÷ twice the cyclic reference."""
    distance: float = 0.0
    """Distance flown per hour, ÷ what the team flies flying non-stop."""
    danger_time: float = 0.0
    """Time spent inside danger zones, as a fraction of the team's flight time."""
    danger_length: float = 0.0
    """Distance flown inside danger zones, as a fraction of the distance flown."""
    desired_paths: float = 0.0
    """Fraction of desired paths not followed by their UAV."""
    overlap: float = 0.0
    """Overlap of the UAVs' territories, as a fraction of their union."""
    clearance: float = 0.0
    """Reward for height above the DEM: the term is −weight × lowest clearance ÷ 100 m."""

    @property
    def is_default(self) -> bool:
        """Whether only average idleness is weighted (the objective before preferences existed)."""
        return all(getattr(self, f.name) == 0 for f in fields(self) if f.name != "average_idleness")


@dataclass(frozen=True)
class Settings:
    schema: int = SCHEMA_VERSION
    name: str = ""
    description: str = ""
    terrain: TerrainSettings = field(default_factory=TerrainSettings)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    learning: LearningSettings = field(default_factory=LearningSettings)
    events: tuple[Event, ...] = ()
    preferences: PreferenceSettings = field(default_factory=PreferenceSettings)
    """Weights of the planning objective (``colmas preferences learn`` writes them)."""


@dataclass(frozen=True)
class Scenario:
    """A validated-shape scenario (structure and references checked; geometry is checked with a terrain)."""

    settings: Settings = field(default_factory=Settings)
    targets: tuple[Target, ...] = ()
    uavs: tuple[Uav, ...] = ()
    zones: tuple[Zone, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    base_dir: str | None = field(default=None, compare=False)
    """Folder that relative paths (the DEM) are resolved against."""

    @property
    def features(self) -> tuple[Feature, ...]:
        return (*self.targets, *self.uavs, *self.zones, *self.constraints)

    def ids(self) -> set[str]:
        return {f.id for f in self.features}

    def get(self, feature_id: str) -> Feature | None:
        for f in self.features:
            if f.id == feature_id:
                return f
        return None

    def target(self, target_id: str) -> Target:
        for t in self.targets:
            if t.id == target_id:
                return t
        raise KeyError(target_id)

    def with_feature(self, feature: Feature) -> Scenario:
        """A copy with ``feature`` added, or replacing the feature of the same id in place."""
        group = _group_of(feature)
        items = list(getattr(self, group))
        for i, f in enumerate(items):
            if f.id == feature.id:
                items[i] = feature
                changes: dict[str, Any] = {group: tuple(items)}
                return replace(self, **changes)
        rest = self.without(feature.id)
        added: dict[str, Any] = {group: (*getattr(rest, group), feature)}
        return replace(rest, **added)

    def without(self, feature_id: str) -> Scenario:
        """A copy without that feature, and without the constraints that named it."""
        def keep_constraint(c: Constraint) -> bool:
            return c.id != feature_id and feature_id not in (c.uav, c.from_target, c.to_target, c.target)

        return replace(
            self,
            targets=tuple(t for t in self.targets if t.id != feature_id),
            uavs=tuple(u for u in self.uavs if u.id != feature_id),
            zones=tuple(z for z in self.zones if z.id != feature_id),
            constraints=tuple(c for c in self.constraints if keep_constraint(c)),
        )

    def with_event(self, event: Event) -> Scenario:
        """The scenario after a timed event: a feature added, removed, or moved (a target, a UAV's start, a
        circular zone; moving anything else changes nothing)."""
        if event.add is not None:
            return self.with_feature(event.add)
        if event.remove is not None:
            return self.without(event.remove)
        if event.move is not None:
            fid, lonlat = event.move
            f = self.get(fid)
            if isinstance(f, Target | Uav):
                return self.with_feature(replace(f, position=lonlat))
            if isinstance(f, Zone) and f.centre is not None:
                return self.with_feature(replace(f, centre=lonlat))
        return self

    def with_settings(self, settings: Settings) -> Scenario:
        return replace(self, settings=settings)

    def new_id(self, prefix: str) -> str:
        """The first ``prefix-N`` not used yet."""
        used = self.ids()
        n = 1
        while f"{prefix}-{n}" in used:
            n += 1
        return f"{prefix}-{n}"


def _group_of(feature: Feature) -> str:
    if isinstance(feature, Target):
        return "targets"
    if isinstance(feature, Uav):
        return "uavs"
    if isinstance(feature, Zone):
        return "zones"
    return "constraints"
