"""The Run panel: start / pause / step / reset, speed, strategy and learning parameters, the live plot.

Commands go to the :class:`~colmas_app.engine.runner.SimulationRunner` (the only way the viewer
talks to the simulation). The controls are honest: Start refuses a scenario without a UAV or a
target (or with problems), the run pauses itself at the scenario's ``horizon_s`` or on convergence
unless "Keep running" is ticked, Start / Pause are enabled only when they can act, Reset and a
strategy switch that would throw learning away ask first, and a constraint the learnt patterns
never exercise is named (:func:`unapplied_constraints`). Strategy and learning parameters are scenario settings: they are applied
through the session (so they are saved and undoable) and then the runner rebuilds its policy.
:meth:`RunPanel.show` is a snapshot consumer: the status line every frame, the average-idleness
uPlot a few times a second.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any, get_args

import numpy as np
import viser
import viser.uplot as uplot

from colmas_app.engine.runner import SimulationRunner
from colmas_app.engine.snapshot import Snapshot
from colmas_app.policies.registry import STRATEGIES
from colmas_app.scenario.model import (
    ExplorationRule,
    ExplorationSettings,
    LearnerDesign,
    LearningSettings,
    Scenario,
)
from colmas_app.viewer.messages import Notices, escape_md
from colmas_app.viewer.session import EditSession

__all__ = ["RunPanel", "SPEEDS", "start_refusal", "unapplied_constraints"]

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
EXPLORATION_RULES: tuple[str, ...] = get_args(ExplorationRule)
LEARNERS: tuple[str, ...] = get_args(LearnerDesign)
"""The learner designs ``qlearning`` runs (docs/learning.md): ``planned`` (default), ``colmas``, ``paper``."""


def _clock(t_s: float) -> str:
    h, rem = divmod(int(t_s), 3600)
    return f"{h} h {rem // 60:02d} min" if h else f"{rem // 60} min {rem % 60:02d} s"


def start_refusal(scenario: Scenario, *, valid: bool) -> str | None:
    """Why a run of ``scenario`` cannot start (None: it can)."""
    missing = [what for what, items in (("a UAV", scenario.uavs), ("a target", scenario.targets)) if not items]
    if missing:
        return (f"Nothing to simulate: the scenario has no {' and no '.join(m.split(' ', 1)[1] for m in missing)}. "
                f"Add {' and '.join(missing)} first (Edit → Mode: add {'UAV' if 'a UAV' in missing else 'target'}).")
    if not valid:
        return "The scenario has problems (see Problems): fix them before starting."
    return None


def unapplied_constraints(scenario: Scenario, snap: Snapshot) -> list[str]:
    """Path constraints that cannot act in the current patterns: their UAV never reaches the initial target.

    A desired or no-flight path (u, a → b) only constrains u's move after a; when u's learnt pattern
    does not contain a (another UAV patrols it), the constraint never takes effect.
    """
    out = []
    for c in scenario.constraints:
        if c.kind == "no_flight_target" or c.uav not in snap.patterns:
            continue
        if c.from_target not in snap.patterns[c.uav].targets:
            out.append(f"{c.id} ({c.kind.replace('_', ' ')} {c.from_target} → {c.to_target} for {c.uav}) never "
                       f"applies: {c.uav}'s pattern does not visit {c.from_target}")
    return out


def status_text(snap: Snapshot, *, horizon_s: float | None = None, stopped: str = "",
                unapplied: list[str] | None = None) -> str:
    """The run's one-paragraph status (markdown)."""
    n = max(1, len(snap.target_ids))
    converged = "**converged** (every pattern stable)" if snap.converged else "learning (patterns not stable yet)"
    stable = sum(1 for p in snap.patterns.values() if p.stable)
    of = f" of {_clock(horizon_s)}" if horizon_s else ""
    text = (f"**{snap.status}** · {escape_md(snap.strategy)} · t = {_clock(snap.time_s)}{of} · {snap.decisions} decisions  \n"
            f"average idleness {snap.average_global_idleness_s / n:,.0f} s per target · "
            f"patterns {len(snap.patterns)}/{len(snap.uav_ids)} ({stable} stable) · {converged}  \n"
            f"visits {snap.visits} · danger-zone crossings {snap.danger_crossings} · "
            f"flown {snap.distance_m / 1000:,.0f} km")
    if snap.message:
        text += f"  \n**{escape_md(snap.message)}**"
    if stopped:
        text += f"  \n**{escape_md(stopped)}**"
    for line in unapplied or []:
        text += f"  \nconstraint {escape_md(line)}"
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
        self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, disabled=True)
        self.step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT, hint="Advance to the next decision")
        self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH, hint="Back to t = 0 (forgets what was learnt)")
        self.speed = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value="x1000")
        self.keep_running = gui.add_checkbox("Keep running", False,
                                             hint="Run past the scenario's horizon and after convergence")
        self.keep_running.on_update(notices.guard(lambda _: self.runner().set_keep_running(self.keep_running.value)))
        self.strategy = gui.add_dropdown("Strategy", STRATEGIES, initial_value=learning.strategy
                                         if learning.strategy in STRATEGIES else STRATEGIES[0])
        with gui.add_folder("Learning parameters", expand_by_default=False):
            self.learner = gui.add_dropdown("Learner", LEARNERS, initial_value=learning.learner,
                                            hint="qlearning's design: planned (a team plan as the prior, learning on "
                                                 "top), colmas (plan-free), paper (the paper's, literally)")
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
            series=(uplot.Series(label="time (h)"),
                    uplot.Series(label="average idleness (s)", stroke="#d62728", width=2)),
            scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
            # The legend under the plot is the hover readout: live values at the cursor's nearest point.
            legend=uplot.Legend(show=True, live=True), cursor=uplot.Cursor(show=True, x=True, y=True),
            title="Average idleness", aspect=1.6)
        self._plotted_at = 0.0
        self._plotted_t = -1.0
        self._syncing = False
        self.stopped = ""
        """Why the run paused itself (horizon, convergence), shown in the status."""
        self._shown_status = ""
        self._unfollow: Callable[[], None] | None = None

        g = notices.guard
        self.start.on_click(g(self._start))
        self.pause.on_click(g(lambda _: self.runner().pause()))
        self.step.on_click(g(self._step))
        self.reset.on_click(g(self._reset))
        self.speed.on_update(g(lambda _: self.runner().set_speed(SPEEDS[self.speed.value])))
        self.strategy.on_update(g(self._learning_changed))
        for w in (self.learner, self.actions, self.alpha, self.gamma, self.rule, self.temperature, self.epsilon):
            w.on_update(g(self._learning_changed))
        self._show_rule()

    # ------------------------------------------------------------------ commands
    def _start(self, event: Any) -> None:
        reason = start_refusal(self.runner().scenario, valid=True) or start_refusal(
            self.session.scenario, valid=self.session.valid)
        if reason is not None:
            self.notices.show(reason, client=getattr(event, "client", None), error=True)
            return
        horizon_s = self.session.scenario.settings.simulation.horizon_s
        if self.runner().engine.time_s >= horizon_s and not self.keep_running.value:
            self.notices.show(f"The run has reached its horizon ({_clock(horizon_s)}): tick Keep running to go on, "
                              "or Reset.", client=getattr(event, "client", None), error=True)
            return
        self.stopped = ""
        self.runner().start()

    def _step(self, event: Any) -> None:
        reason = start_refusal(self.runner().scenario, valid=True)
        if reason is not None:
            self.notices.show(reason, client=getattr(event, "client", None), error=True)
            return
        self.runner().step()

    def _reset(self, event: Any) -> None:
        if self.runner().engine.decisions == 0:
            self.do_reset()
            return
        self.confirm(getattr(event, "client", None), "Reset the run?",
                     "Back to t = 0: what the UAVs have learnt so far is forgotten.", "Reset", self.do_reset)

    def do_reset(self) -> None:
        self.stopped = ""
        self.runner().reset()

    def confirm(self, client: viser.ClientHandle | None, title: str, text: str, action: str,
                on_yes: Callable[[], None], on_no: Callable[[], None] | None = None) -> None:
        """Ask ``client`` first (a modal with ``action`` / Cancel); without a client, just act."""
        if client is None:
            on_yes()
            return
        g = self.notices.guard
        with client.gui.add_modal(title) as modal:
            client.gui.add_markdown(text)
            yes = client.gui.add_button(action, color="red")
            no = client.gui.add_button("Cancel")

        def answer(ok: bool) -> None:
            modal.close()
            (on_yes if ok else (on_no or (lambda: None)))()

        yes.on_click(g(lambda _: answer(True)))
        no.on_click(g(lambda _: answer(False)))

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
        learner: Any = self.learner.value
        exploration: ExplorationSettings = replace(old.exploration, rule=rule, temperature=float(self.temperature.value),
                                                   epsilon=float(self.epsilon.value))
        return replace(old, strategy=self.strategy.value, learner=learner, actions=int(self.actions.value),
                       alpha=float(self.alpha.value), gamma=float(self.gamma.value), exploration=exploration)

    def _learning_changed(self, event: Any = None) -> None:
        self._show_rule()
        if self._syncing:
            return
        s = self.session.scenario
        learning = self.learning_settings()
        if learning == s.settings.learning:
            return
        if self.runner().engine.decisions == 0:
            self._apply_learning(learning)
            return
        self.confirm(getattr(event, "client", None), "Change the learning settings?",
                     f"Strategy {learning.strategy} restarts the run: what the UAVs have learnt so far is forgotten.",
                     "Restart with these settings", lambda: self._apply_learning(learning), self.sync)

    def _apply_learning(self, learning: LearningSettings) -> None:
        s = self.session.scenario
        self.stopped = ""
        self.session.apply(s.with_settings(replace(s.settings, learning=learning)), "learning settings")
        self.runner().set_strategy(learning.strategy)
        design = f"learner {learning.learner}, " if learning.strategy == "qlearning" else ""
        self.notices.show(f"Strategy {learning.strategy} ({design}k = {learning.actions}, alpha = {learning.alpha}, "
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
        for widget, value in ((self.learner, learning.learner), (self.actions, learning.actions),
                              (self.alpha, learning.alpha),
                              (self.gamma, learning.gamma), (self.rule, learning.exploration.rule),
                              (self.temperature, learning.exploration.temperature),
                              (self.epsilon, learning.exploration.epsilon)):
            if widget.value != value:
                widget.value = value  # type: ignore[misc]  # viser's dropdown setter is untyped
        if learning.strategy in STRATEGIES and self.strategy.value != learning.strategy:
            self.strategy.value = learning.strategy  # type: ignore[misc]

    def show(self, snap: Snapshot) -> None:
        """Snapshot consumer: buttons and the horizon every frame; status and plot at most every PLOT_PERIOD_S."""
        self._buttons(snap.status)
        horizon_s = self.session.scenario.settings.simulation.horizon_s
        now = time.perf_counter()
        if now - self._plotted_at < PLOT_PERIOD_S and snap.status == "running":
            return
        self._plotted_at = now
        self.status.content = status_text(snap, horizon_s=horizon_s, stopped=self.stopped,
                                          unapplied=unapplied_constraints(self.session.scenario, snap))
        if snap.time_s == self._plotted_t:
            return
        self._plotted_t = snap.time_s
        if snap.time_s <= 0 or len(snap.series_t_s) == 0:
            self.plot.data = (np.zeros(1), np.zeros(1))
        else:
            # The series is thinned as it grows; the plot always ends at the status line's time and value.
            t, v = np.asarray(snap.series_t_s, dtype=float), np.asarray(snap.series_avg_idleness_s, dtype=float)
            if snap.time_s > t[-1]:
                t = np.append(t, snap.time_s)
                v = np.append(v, snap.average_global_idleness_s / max(1, len(snap.target_ids)))
            self.plot.data = (t / 3600.0, v)

    def follow(self, runner: SimulationRunner) -> None:
        """Watch every snapshot the runner publishes (not only the ones drawn) for the horizon and convergence."""
        if self._unfollow is not None:
            self._unfollow()
        self._unfollow = runner.subscribe(self.watch)

    def watch(self, snap: Snapshot) -> None:
        """Pause the run at the scenario's horizon or on convergence, unless Keep running is ticked (the
        runner pauses itself exactly at the horizon: its paused snapshot gets the reason too)."""
        if snap.status not in ("running", "paused") or self.keep_running.value or self.stopped:
            return
        if snap.status == "paused" and snap.time_s < self.session.scenario.settings.simulation.horizon_s:
            return
        horizon_s = self.session.scenario.settings.simulation.horizon_s
        if snap.time_s >= horizon_s:
            self.stopped = f"Stopped at the horizon ({_clock(horizon_s)}): tick Keep running to go on."
        elif snap.converged:
            self.stopped = "Stopped: converged (every pattern stable). Tick Keep running to go on."
        if self.stopped:
            self.runner().pause()

    def _buttons(self, status: str) -> None:
        """Start only when not running, Pause only while running."""
        if status == self._shown_status:
            return
        self._shown_status = status
        self.start.disabled = status in ("running", "error")
        self.pause.disabled = status != "running"
