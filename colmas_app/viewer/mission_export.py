"""Files-tab buttons that download the current patterns for a flight controller: QGroundControl plans and KML.

One ``<uav>.plan`` per UAV with a pattern (:mod:`colmas_app.export.plan`) and one ``patrol.kml``
(:mod:`colmas_app.export.kml`), built from the runner's engine under its lock. Before any pattern
exists the user is told to run first.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser

from colmas_app.engine.runner import SimulationRunner
from colmas_app.export.kml import solution_kml
from colmas_app.export.plan import mission_plans, plan_bytes
from colmas_app.viewer.messages import Notices

__all__ = ["MissionExport"]


class MissionExport:
    """The "Export QGroundControl plans" and "Export KML" buttons."""

    def __init__(self, server: viser.ViserServer, runner: Callable[[], SimulationRunner], notices: Notices,
                 send: Callable[[viser.ClientHandle | None, str, bytes], None]) -> None:
        self.runner = runner
        self.notices = notices
        self.send = send
        gui = server.gui
        self.plans = gui.add_button("Export QGroundControl plans", icon=viser.Icon.DRONE,
                                    hint="One .plan mission per UAV: takeoff, its targets at its altitude AMSL, looped")
        self.kml = gui.add_button("Export KML", icon=viser.Icon.WORLD,
                                  hint="Patterns, targets and UAV starts for Google Earth")
        self.plans.on_click(notices.guard(self._plans))
        self.kml.on_click(notices.guard(self._kml))

    def _plans(self, event: viser.GuiEvent[Any]) -> None:
        r = self.runner()
        with r.lock:
            plans = mission_plans(r.engine, r.terrain)
        if not plans:
            self.notices.show("No pattern yet: run the simulation until the UAVs settle into patterns, then export.",
                              client=event.client, error=True)
            return
        for uav, doc in plans.items():
            self.send(event.client, f"{uav}.plan", plan_bytes(doc))
        missing = [u for u in r.engine.space.uavs if u not in plans]
        self.notices.show(f"Exported {len(plans)} QGroundControl plan(s): {', '.join(f'{u}.plan' for u in plans)}"
                          + (f"; no pattern yet for {', '.join(missing)}" if missing else "") + ".")

    def _kml(self, event: viser.GuiEvent[Any]) -> None:
        r = self.runner()
        with r.lock:
            content = solution_kml(r.engine, r.terrain, name=r.scenario.settings.name or "COLMAS patrol")
        self.send(event.client, "patrol.kml", content)
        self.notices.show("Exported patrol.kml.")
