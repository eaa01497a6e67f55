"""The Run panel: start / pause / step / reset, speed, strategy and learning parameters, the live plot.

Commands go to the :class:`~colmas_app.engine.runner.SimulationRunner` (the only way the viewer
talks to the simulation). Strategy and learning parameters are scenario settings: they are applied
through the session (so they are saved and undoable) and then the runner rebuilds its policy.
:meth:`RunPanel.show` is a snapshot consumer: the status line every frame, the average-idleness
uPlot a few times a second.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import viser
import viser.uplot as uplot

from colmas_app.engine.runner import SimulationRunner
from colmas_app.engine.snapshot import Snapshot
from colmas_app.policies.registry import STRATEGIES
from colmas_app.scenario.model import ExplorationSettings, LearningSettings
from colmas_app.viewer.messages import Notices, escape_md
from colmas_app.viewer.session import EditSession

__all__ = ["RunPanel", "SPEEDS"]

SPEEDS: dict[str, float | None] = {
    "x1 (real time)": 1.0,
    "x10": 10.0,
    "x100": 100.0,
    "x1000": 1000.0,
    "x10000": 10000.0,
    "as fast as possible": None,
}
"""Speed choices: simulated seconds per wall second (None = as fast as the machine goes)."""
PLOT_PERIOD_S = 0.25
"""The plot ships its whole series and a markdown update re-renders the panel: 4 times a second is plenty."""
EXPLORATION_RULES = ("softmax", "epsilon_greedy", "greedy")


def _clock(t_s: float) -> str:
    h, rem = divmod(int(t_s), 3600)
    return f"{h} h {rem // 60:02d} min" if h else f"{rem // 60} min {rem % 60:02d} s"


def status_text(snap: Snapshot) -> str:
    """The run's one-paragraph status (markdown)."""
    n = max(1, len(snap.target_ids))
    converged = "**converged** (every pattern stable)" if snap.converged else "learning (patterns not stable yet)"
    stable = sum(1 for p in snap.patterns.values() if p.stable)
    text = (f"**{snap.status}** · {escape_md(snap.strategy)} · t = {_clock(snap.time_s)} · {snap.decisions} decisions  \n"
            f"average idleness {snap.average_global_idleness_s / n:,.0f} s per target · "
            f"patterns {len(snap.patterns)}/{len(snap.uav_ids)} ({stable} stable) · {converged}  \n"
            f"visits {snap.visits} · danger-zone crossings {snap.danger_crossings} · "
            f"flown {snap.distance_m / 1000:,.0f} km")
    if snap.message:
        text += f"  \n**{escape_md(snap.message)}**"
    return text


class RunPanel:
    """Run controls and the live idleness plot."""

    def __init__(self, server: viser.ViserServer, runner: Callable[[], SimulationRunner], session: EditSession,
                 notices: Notices) -> None:
        self.server = server
        self.runner = runner
        self.session = session
        self.notices = notices
        gui = server.gui
        learning = session.scenario.settings.learning
        self.start = gui.add_button("Start", icon=viser.Icon.PLAYER_PLAY, color="green")
        self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
        self.step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT, hint="Advance to the next decision")
        self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH, hint="Back to t = 0 (forgets what was learnt)")
        self.speed = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value="x1000")
        self.strategy = gui.add_dropdown("Strategy", STRATEGIES, initial_value=learning.strategy
                                         if learning.strategy in STRATEGIES else STRATEGIES[0])
        with gui.add_folder("Learning parameters", expand_by_default=False):
            self.actions = gui.add_number("k actions", learning.actions, min=1, max=20, step=1,
                                          hint="The learner chooses among the k nearest targets")
            self.alpha = gui.add_number("alpha", learning.alpha, min=0.001, max=1.0, step=0.01)
            self.gamma = gui.add_number("gamma", learning.gamma, min=0.0, max=0.999, step=0.01)
            self.rule = gui.add_dropdown("Exploration", EXPLORATION_RULES, initial_value=learning.exploration.rule)
            self.temperature = gui.add_number("Temperature", learning.exploration.temperature, min=0.001, step=0.1)
            self.epsilon = gui.add_number("Epsilon", learning.exploration.epsilon, min=0.0, max=1.0, step=0.05)
        self.status = gui.add_markdown("**idle**")
        self.plot = gui.add_uplot(
            data=(np.zeros(1), np.zeros(1)),
            series=(uplot.Series(label="simulated time (h)"),
                    uplot.Series(label="average idleness per target (s)", stroke="#d62728", width=2)),
            scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
            title="Average idleness", aspect=1.6)
        self._plotted_at = 0.0
        self._plotted_n = -1
        self._syncing = False

        g = notices.guard
        self.start.on_click(g(lambda _: self.runner().start()))
        self.pause.on_click(g(lambda _: self.runner().pause()))
        self.step.on_click(g(lambda _: self.runner().step()))
        self.reset.on_click(g(lambda _: self.runner().reset()))
        self.speed.on_update(g(lambda _: self.runner().set_speed(SPEEDS[self.speed.value])))
        self.strategy.on_update(g(lambda _: self._learning_changed()))
        for w in (self.actions, self.alpha, self.gamma, self.rule, self.temperature, self.epsilon):
            w.on_update(g(lambda _: self._learning_changed()))
        self._show_rule()

    def apply_speed(self) -> None:
        """Tell a (new) runner the chosen speed."""
        self.runner().set_speed(SPEEDS[self.speed.value])

    def _show_rule(self) -> None:
        self.temperature.visible = self.rule.value == "softmax"
        self.epsilon.visible = self.rule.value == "epsilon_greedy"

    def learning_settings(self) -> LearningSettings:
        """The scenario's learning settings with the panel's values."""
        old = self.session.scenario.settings.learning
        rule: Any = self.rule.value
        exploration: ExplorationSettings = replace(old.exploration, rule=rule, temperature=float(self.temperature.value),
                                                   epsilon=float(self.epsilon.value))
        return replace(old, strategy=self.strategy.value, actions=int(self.actions.value), alpha=float(self.alpha.value),
                       gamma=float(self.gamma.value), exploration=exploration)

    def _learning_changed(self) -> None:
        self._show_rule()
        if self._syncing:
            return
        s = self.session.scenario
        learning = self.learning_settings()
        if learning == s.settings.learning:
            return
        self.session.apply(s.with_settings(replace(s.settings, learning=learning)), "learning settings")
        self.runner().set_strategy(learning.strategy)
        self.notices.show(f"Strategy {learning.strategy} (k = {learning.actions}, alpha = {learning.alpha}, "
                          f"gamma = {learning.gamma}, {learning.exploration.rule}); the run restarts.")

    def sync(self) -> None:
        """Show the scenario's learning settings (after undo or a loaded file)."""
        learning = self.session.scenario.settings.learning
        self._syncing = True
        try:
            self._set_values(learning)
        finally:
            self._syncing = False
        self._show_rule()

    def _set_values(self, learning: LearningSettings) -> None:
        for widget, value in ((self.actions, learning.actions), (self.alpha, learning.alpha),
                              (self.gamma, learning.gamma), (self.rule, learning.exploration.rule),
                              (self.temperature, learning.exploration.temperature),
                              (self.epsilon, learning.exploration.epsilon)):
            if widget.value != value:
                widget.value = value  # type: ignore[misc]  # viser's dropdown setter is untyped
        if learning.strategy in STRATEGIES and self.strategy.value != learning.strategy:
            self.strategy.value = learning.strategy  # type: ignore[misc]

    def show(self, snap: Snapshot) -> None:
        """Snapshot consumer: the status line and the plot, each at most every PLOT_PERIOD_S while running."""
        now = time.perf_counter()
        if now - self._plotted_at < PLOT_PERIOD_S and snap.status == "running":
            return
        self._plotted_at = now
        self.status.content = status_text(snap)
        n = len(snap.series_t_s)
        if n != self._plotted_n:
            self._plotted_n = n
            if n == 0:
                self.plot.data = (np.zeros(1), np.zeros(1))
            else:
                self.plot.data = (np.asarray(snap.series_t_s) / 3600.0, np.asarray(snap.series_avg_idleness_s))
