"""The Preferences tab: draw the patrol you like, learn the weights it implies, adjust them, plan again.

*Draw patrol*: choose a UAV, press **Draw patrol**, click its targets in order on the map, press
**Close cycle** (the walk returns to its first target); repeat for other UAVs. Each drawn walk is shown
in its UAV's colour. **Load expert solution** takes a solution GeoJSON's patterns instead; *Edit
patrols* (:mod:`colmas_app.viewer.patrol_editing`) takes the current patterns (the running
simulation's, or the last plan's) and reorders targets or moves them between UAVs.
**Learn preferences** recovers the weights under which the drawn solution is optimal
(:mod:`colmas_app.preferences.irl`) and sets the sliders; each slider is labelled with its meaning in
words. **Plan with these weights** runs the weighted planner on the current scenario and shows its
patterns (thin lines in the UAV colours) and its features next to the default weights' plan;
**Re-run learner with these weights** runs the Q-learner (strategy ``qlearning``) headless under the
weights with the ``weighted`` reward and under the default weights, and shows the patterns each
settles on the same way (:func:`colmas_app.preferences.workflow.learn_side_by_side`).
**Save weights to scenario** writes them into ``colmas.preferences`` (undoable like any edit).
Learning, planning and re-running run in a background thread; the status line says when they finish.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import viser

from colmas_app.errors import ScenarioError
from colmas_app.evaluation.features import FEATURE_NAMES, weight_vector
from colmas_app.preferences.candidates import Candidate, PreferenceContext, preferences_of
from colmas_app.preferences.editing import Walks
from colmas_app.preferences.expert import drawn_expert, expert_from_document
from colmas_app.preferences.irl import learn_preferences
from colmas_app.preferences.workflow import FEATURE_LABELS, WEIGHT_MEANINGS, learn_side_by_side
from colmas_app.scenario.model import PreferenceSettings
from colmas_app.viewer.authoring import pick_feature
from colmas_app.viewer.messages import Notices
from colmas_app.viewer.patrol_editing import PatrolEditing, Patterns
from colmas_app.viewer.scene import MapScene
from colmas_app.viewer.session import EditSession
from colmas_app.viewer.shapes import hex_rgb
from colmas_app.world.load import build_world

__all__ = ["PreferencesPanel"]

PICK_MARKERS = 4.0
"""A click picks the target within this many marker radii."""
NO_UAV = "(no UAV)"
MAX_EXPERT_BYTES = 20 * 2**20
"""Largest solution upload accepted [bytes]."""


class PreferencesPanel:
    """The Preferences tab (see the module docstring)."""

    def __init__(self, server: viser.ViserServer, session: EditSession, scene: MapScene, notices: Notices,
                 *, before_drawing: Callable[[], None] = lambda: None,
                 tolerance_m: Callable[[viser.SceneClickEvent, tuple[float, float]], float] | None = None,
                 run_patterns: Patterns = lambda: None,
                 on_click: Callable[[Callable[[Any], None]], None]) -> None:
        """``on_click`` subscribes a handler to map clicks (the editor's: each click once, in order)."""
        self.server = server
        self.session = session
        self.map = scene
        self.notices = notices
        self.before_drawing = before_drawing
        self.tolerance_m = tolerance_m
        """Ground metres a click may miss a target by (the editor's: a fixed number of screen pixels)."""
        self.drawn: dict[str, list[str]] = {}
        """UAV → the targets clicked for it, in order (closed once its cycle is closed)."""
        self.drawing: str | None = None
        """The UAV whose walk is being clicked, or None."""
        self.planned: Candidate | None = None
        self.default_plan: Candidate | None = None
        self._thread: threading.Thread | None = None
        self._lines: dict[str, viser.LineSegmentsHandle] = {}
        gui = server.gui
        gui.add_markdown("Draw the patrol you like, learn the weights it implies, then plan with them.")
        with gui.add_folder("Draw patrol"):
            self.uav = gui.add_dropdown("Patrol UAV", (NO_UAV,), hint="The UAV whose patrol you draw")
            self.draw_button = gui.add_button("Draw patrol", icon=viser.Icon.PENCIL,
                                              hint="Then click this UAV's targets in order on the map")
            self.close_button = gui.add_button("Close cycle", icon=viser.Icon.CIRCLE_CHECK, disabled=True)
            self.clear_button = gui.add_button("Clear drawn patrols", icon=viser.Icon.ERASER)
            self.upload = gui.add_upload_button("Load expert solution", icon=viser.Icon.UPLOAD,
                                                mime_type=".geojson,.json,application/geo+json,application/json",
                                                hint="A solution GeoJSON (exported, or edited in QGIS): its "
                                                     "patterns become the drawn patrols")
            self.drawn_text = gui.add_markdown("_No patrol drawn yet._")
        self.editing = PatrolEditing(server, notices, walks=lambda: self.drawn, set_walks=self._set_walks,
                                     status=lambda text: setattr(self.status, "content", text),
                                     positions=self._positions, sources=(run_patterns, self._last_patterns),
                                     uav_ids=lambda: tuple(u.id for u in self.session.scenario.uavs))
        with gui.add_folder("Weights"):
            self.learn_button = gui.add_button("Learn preferences", icon=viser.Icon.BULB,
                                               hint="Recover the weights under which the drawn patrol is best")
            prefs = session.scenario.settings.preferences
            self.sliders = {n: gui.add_slider(WEIGHT_MEANINGS[n], min=0.0, max=1.0, step=0.01,
                                              initial_value=min(1.0, float(getattr(prefs, n))), hint=n)
                            for n in FEATURE_NAMES}
            self.plan_button = gui.add_button("Plan with these weights", icon=viser.Icon.PLAYER_PLAY)
            self.rerun_button = gui.add_button("Re-run learner with these weights", icon=viser.Icon.BRAIN,
                                               hint="The Q-learner under these weights (weighted reward), "
                                                    "next to it under the default weights")
            self.save_button = gui.add_button("Save weights to scenario", icon=viser.Icon.DEVICE_FLOPPY)
        self.status = gui.add_markdown("")
        self.result = gui.add_markdown("")
        self.draw_button.on_click(notices.guard(lambda _: self.start_drawing(str(self.uav.value))))
        self.close_button.on_click(notices.guard(lambda _: self.close_cycle()))
        self.clear_button.on_click(notices.guard(lambda _: self.clear()))
        self.upload.on_upload(notices.guard(lambda _: self.load_expert(self.upload.value.content)))
        self.learn_button.on_click(notices.guard(lambda _: self.learn()))
        self.plan_button.on_click(notices.guard(lambda _: self.plan()))
        self.rerun_button.on_click(notices.guard(lambda _: self.rerun()))
        self.save_button.on_click(notices.guard(lambda _: self.save()))
        on_click(notices.guard(self._on_click))
        session.on_change(lambda _change: self.refresh())
        session.on_select(self.editing.select)
        self.refresh()

    # ------------------------------------------------------------------ following the session
    def refresh(self) -> None:
        """Follow the session: the UAV choices, drawn walks of UAVs or targets that no longer exist."""
        s = self.session.scenario
        ids = tuple(u.id for u in s.uavs) or (NO_UAV,)
        if tuple(self.uav.options) != ids:
            current = self.uav.value
            self.uav.options = ids
            self.uav.value = current if current in ids else ids[0]  # type: ignore[misc]  # viser's setter
        targets = {t.id for t in s.targets}
        self.drawn = {u: [t for t in w if t in targets] for u, w in self.drawn.items() if u in ids}
        self._show_drawn()

    def weights(self) -> np.ndarray:
        return np.array([float(self.sliders[n].value) for n in FEATURE_NAMES])

    # ------------------------------------------------------------------ drawing
    def start_drawing(self, uav: str) -> None:
        if uav not in {u.id for u in self.session.scenario.uavs}:
            self.status.content = "Add a UAV first: a patrol belongs to one UAV."
            return
        self.before_drawing()
        self.drawing = uav
        self.drawn[uav] = []
        self.close_button.disabled = False
        self.status.content = f"Drawing **{uav}**: click its targets in order, then **Close cycle**."
        self._show_drawn()

    def _on_click(self, event: Any) -> None:
        """A click on the map (a scene or node click event: both carry the ray)."""
        if self.drawing is None:
            return
        xy = self.map.frame.pick(event.ray_origin, event.ray_direction)
        if xy is not None:
            self.click_at(xy, tolerance_m=self.tolerance_m(event, xy) if self.tolerance_m else None)

    def click_at(self, xy: tuple[float, float], *, tolerance_m: float | None = None) -> None:
        """Add the target nearest to local ``xy`` [m] (within ``tolerance_m``) to the walk being drawn."""
        if self.drawing is None:
            return
        reach = max(tolerance_m or 0.0, PICK_MARKERS * self.map.frame.marker_m)
        target = pick_feature(self.session.scenario, self.map.frame, xy, reach, kinds=("target",))
        if target is None:
            self.status.content = "Click on a target (none is close to that click)."
            return
        walk = self.drawn[self.drawing]
        if walk and walk[-1] == target:
            return
        walk.append(target)
        self.status.content = f"Drawing **{self.drawing}**: {' → '.join(walk)}"
        self._show_drawn()

    def close_cycle(self) -> None:
        uav = self.drawing
        if uav is None:
            return
        walk = self.drawn[uav]
        if len(walk) < 2:
            self.status.content = "Click at least two targets before closing the cycle."
            return
        if walk[-1] == walk[0]:
            walk.pop()
        self.drawing = None
        self.close_button.disabled = True
        self.status.content = f"Patrol of **{uav}** closed ({len(walk)} stops)."
        self._show_drawn()

    def load_expert(self, content: bytes) -> None:
        """Take the patterns of a solution GeoJSON as the drawn patrols (every problem shown at once)."""
        if len(content) > MAX_EXPERT_BYTES:
            self.status.content = f"That file is larger than {MAX_EXPERT_BYTES // 2**20} MB: not a solution file?"
            return
        try:
            doc = json.loads(content)
            expert = expert_from_document(doc, build_world(self.session.scenario, self.session.terrain, check=False),
                                          source="uploaded solution")
        except (ValueError, UnicodeDecodeError) as exc:
            self.status.content = f"Cannot read the solution: {exc}"
            return
        except ScenarioError as exc:
            self.status.content = "  \n".join(exc.report().splitlines())
            return
        self.drawn = {u: list(c) for u, c in expert.cycles.items()}
        self.drawing = None
        self.close_button.disabled = True
        self.status.content = f"Loaded {len(self.drawn)} patrols as the expert ({', '.join(sorted(set(expert.source.values())))})."
        self._show_drawn()

    def clear(self) -> None:
        self.drawn, self.drawing = {}, None
        self.close_button.disabled = True
        self._show_drawn()

    def _positions(self) -> dict[str, tuple[float, float]]:
        """Local positions [m] of the scenario's targets."""
        s = self.session.scenario
        terrain = self.map.frame.terrain
        out = {}
        for t in s.targets:
            x, y = terrain.to_xy(*t.position)
            out[t.id] = (float(x), float(y))
        return out

    def _last_patterns(self) -> tuple[str, dict[str, tuple[str, ...]]] | None:
        plan = self.planned
        return None if plan is None else (f"the last plan ({plan.name})", plan.cycles)

    def _set_walks(self, walks: Walks, message: str) -> None:
        self.drawn = {u: list(w) for u, w in walks.items()}
        self.drawing = None
        self.close_button.disabled = True
        self.status.content = message
        self._show_drawn()

    def _show_drawn(self) -> None:
        self.editing.refresh()
        lines = [f"- **{u}**: {' → '.join(w)}{' → …' if u == self.drawing else ' ↺'}" for u, w in self.drawn.items() if w]
        self.drawn_text.content = "\n".join(lines) if lines else "_No patrol drawn yet._"
        self._draw_lines("drawn", {u: w for u, w in self.drawn.items() if len(w) >= 2},
                         closed={u: u != self.drawing for u in self.drawn})

    def _draw_lines(self, layer: str, walks: dict[str, list[str]], *, closed: dict[str, bool]) -> None:
        for key in [k for k in self._lines if k.startswith(layer + "/")]:
            self._lines.pop(key).remove()
        frame = self.map.frame
        s = self.session.scenario
        colours = {u.id: hex_rgb(u.colour) for u in s.uavs}
        up = 3.0 * frame.marker_m if layer == "drawn" else 1.5 * frame.marker_m
        for u, walk in walks.items():
            pos = [s.target(t).position for t in walk]
            lon = np.array([p[0] for p in pos])
            lat = np.array([p[1] for p in pos])
            x, y = frame.terrain.to_xy(lon, lat)
            pts = frame.ground(x, y, above_m=up)
            if closed.get(u, True):
                pts = np.vstack([pts, pts[:1]])
            segs = np.stack([pts[:-1], pts[1:]], axis=1)
            self._lines[f"{layer}/{u}"] = self.server.scene.add_line_segments(
                f"/preferences/{layer}/{u}", points=segs, colors=colours.get(u, (0, 0, 0)),
                thickness=6.0 if layer == "drawn" else 3.0, thickness_units="screen")

    # ------------------------------------------------------------------ learning and planning
    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _background(self, what: str, job: Callable[[], None]) -> None:
        if self.busy:
            self.status.content = "Still working on the previous request…"
            return
        if not self.session.valid:
            self.status.content = "Fix the scenario's problems first (see the problems list)."
            return
        self.status.content = f"{what}…"

        def run() -> None:
            try:
                job()
            except Exception as exc:  # shown to the user; the panel stays usable
                self.status.content = f"{what} failed: {exc}"

        self._thread = threading.Thread(target=run, name=f"preferences: {what}", daemon=True)
        self._thread.start()

    def _context(self) -> PreferenceContext:
        return PreferenceContext(build_world(self.session.scenario, self.session.terrain))

    def learn(self) -> None:
        """Recover weights from the drawn patrols (every target must be in one)."""
        drawn = {u: w for u, w in self.drawn.items() if len(w) >= 2}
        missing = [t.id for t in self.session.scenario.targets if not any(t.id in w for w in drawn.values())]
        if not drawn or missing:
            self.status.content = (f"Draw patrols that visit every target first (missing: {', '.join(missing)})."
                                   if drawn else "Draw a patrol first.")
            return

        def job() -> None:
            result = learn_preferences(self._context(), drawn_expert(drawn))
            for n, v in zip(FEATURE_NAMES, result.weights, strict=True):
                self.sliders[n].value = round(float(v), 2)  # type: ignore[misc]  # viser's setter
            shown = ", ".join(f"{WEIGHT_MEANINGS[n]} {v:.2f}" for n, v in zip(FEATURE_NAMES, result.weights, strict=True)
                              if v >= 0.005)
            self.status.content = (f"Learned in {result.wall_s:.1f} s against {len(result.candidates)} alternatives "
                                   f"(margin {result.margin:+.3f}): {shown}")

        self._background("Learning preferences", job)

    def plan(self) -> None:
        """Plan with the sliders' weights; show the patterns and the features next to the defaults."""
        w = self.weights()
        if not w.any():
            self.status.content = "Give at least one weight a value above 0."
            return

        def job() -> None:
            ctx = self._context()
            mine = ctx.plan(w, name="these weights")
            default = ctx.plan(weight_vector(PreferenceSettings()), name="default weights", seeds=[mine.cycles])
            self._show_result(mine, default, "Planned with these weights")

        self._background("Planning", job)

    def rerun(self) -> None:
        """Run the Q-learner under the sliders' weights (weighted reward) and under the defaults; show both."""
        prefs = preferences_of(self.weights())
        if not self.weights().any():
            self.status.content = "Give at least one weight a value above 0."
            return

        def job() -> None:
            mine, default = learn_side_by_side(self._context(), prefs)
            self._show_result(mine, default, "The learner under these weights (weighted reward) settled on")

        self._background("Re-running the learner", job)

    def _show_result(self, mine: Candidate, default: Candidate, what: str) -> None:
        """``mine``'s patterns on the map, both candidates' features side by side, its walks in the status."""
        self.planned, self.default_plan = mine, default
        self._draw_lines("planned", {u: list(c) for u, c in mine.cycles.items() if len(c) >= 2}, closed={})
        rows = [f"| feature | {mine.name} | {default.name} |", "|---|---|---|"]
        for key, label in FEATURE_LABELS.items():
            a, b = getattr(mine.features, key), getattr(default.features, key)
            rows.append(f"| {label} | {a:,.3g} | {b:,.3g} |")
        self.result.content = "\n".join(rows)
        self.status.content = f"{what}: " + "; ".join(f"{u}: {' → '.join(c)}" for u, c in mine.cycles.items() if c)

    def save(self) -> None:
        s = self.session.scenario
        prefs = preferences_of(self.weights())
        if prefs == s.settings.preferences:
            self.status.content = "The scenario already has these weights."
            return
        self.session.apply(s.with_settings(replace(s.settings, preferences=prefs)), "set preferences")
        self.notices.show("Saved the weights to the scenario's colmas.preferences.")
