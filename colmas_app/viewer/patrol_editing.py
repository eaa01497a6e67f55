"""The Preferences tab's "Edit patrols" folder: the current patterns as the expert, then edit them.

**Take current patterns** copies the UAVs' cyclic patterns into the drawn patrols: those of the
running (or paused) simulation when it has any, otherwise those of the last plan or learner re-run
of the tab. Targets the patterns miss are inserted where they add the least length (the status line
names them). Then, for the target chosen in **Edit target** (or selected on the map):
**Earlier** / **Later** move it one stop in its UAV's cycle, and **Move target** hands it to the UAV
chosen in **To UAV** (inserted where it lengthens that walk least). To re-draw one UAV's cycle
instead, use **Draw patrol** above. Every edit redraws the drawn patrols in the UAVs' colours.
The operations themselves are :mod:`colmas_app.preferences.editing`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence

import viser

from colmas_app.preferences.editing import EditError, Walks, owner, reassign, shift, take_patterns
from colmas_app.viewer.messages import Notices

__all__ = ["NO_TARGET", "PatrolEditing"]

NO_TARGET = "(no target)"

Patterns = Callable[[], tuple[str, Mapping[str, Sequence[str]]] | None]
"""Where current patterns come from: (what they are, UAV → cycle), or None when there are none."""


def _reported(edit: Callable[..., None]) -> Callable[..., None]:
    """An edit that cannot be made says why on the status line and changes nothing."""

    @functools.wraps(edit)
    def run(self: PatrolEditing, *args: int) -> None:
        try:
            edit(self, *args)
        except EditError as exc:
            self.status(str(exc))

    return run


class PatrolEditing:
    """The folder's widgets and what they do (see the module docstring).

    ``walks`` / ``set_walks`` read and replace the tab's drawn patrols (``set_walks`` also redraws them
    and shows a status line), ``positions`` gives the targets' local positions [m], ``sources`` the
    places current patterns come from, first that has some wins, and ``uav_ids`` the scenario's UAVs.
    """

    def __init__(self, server: viser.ViserServer, notices: Notices, *, walks: Callable[[], Walks],
                 set_walks: Callable[[Walks, str], None], status: Callable[[str], None],
                 positions: Callable[[], dict[str, tuple[float, float]]], sources: Sequence[Patterns],
                 uav_ids: Callable[[], tuple[str, ...]]) -> None:
        self.walks = walks
        self.set_walks = set_walks
        self.status = status
        self.positions = positions
        self.sources = sources
        self.uav_ids = uav_ids
        gui = server.gui
        with gui.add_folder("Edit patrols"):
            self.take_button = gui.add_button("Take current patterns", icon=viser.Icon.COPY,
                                              hint="The UAVs' patterns (running simulation, else the last plan) "
                                                   "become the drawn patrols, to edit here")
            self.target = gui.add_dropdown("Edit target", (NO_TARGET,),
                                           hint="A target of the drawn patrols (selecting it on the map picks it too)")
            self.earlier = gui.add_button("Earlier", icon=viser.Icon.ARROW_UP, hint="One stop earlier in its cycle")
            self.later = gui.add_button("Later", icon=viser.Icon.ARROW_DOWN, hint="One stop later in its cycle")
            self.to_uav = gui.add_dropdown("To UAV", ("(no UAV)",), hint="The UAV that should patrol the target")
            self.move_button = gui.add_button("Move target", icon=viser.Icon.ARROWS_EXCHANGE,
                                              hint="Hand the target to the UAV chosen in To UAV")
        self.take_button.on_click(notices.guard(lambda _: self.take()))
        self.earlier.on_click(notices.guard(lambda _: self.shift(-1)))
        self.later.on_click(notices.guard(lambda _: self.shift(1)))
        self.move_button.on_click(notices.guard(lambda _: self.move()))

    def refresh(self) -> None:
        """Follow the drawn patrols and the scenario's UAVs: the choices of both dropdowns."""
        targets = tuple(dict.fromkeys(t for w in self.walks().values() for t in w)) or (NO_TARGET,)
        if tuple(self.target.options) != targets:
            current = self.target.value
            self.target.options = targets
            self.target.value = current if current in targets else targets[0]  # type: ignore[misc]  # viser's setter
        uavs = self.uav_ids() or ("(no UAV)",)
        if tuple(self.to_uav.options) != uavs:
            current = self.to_uav.value
            self.to_uav.options = uavs
            self.to_uav.value = current if current in uavs else uavs[0]  # type: ignore[misc]  # viser's setter

    def select(self, feature_id: str | None) -> None:
        """A feature was selected on the map: edit it when it is a target of the drawn patrols."""
        if feature_id is not None and feature_id in self.target.options:
            self.target.value = feature_id  # type: ignore[misc]  # viser's setter

    @property
    def chosen(self) -> str:
        t = str(self.target.value)
        if t == NO_TARGET:
            raise EditError("Take the current patterns (or draw a patrol) first, then choose a target to edit.")
        return t

    # ------------------------------------------------------------------ the edits
    @_reported
    def take(self) -> None:
        for source in self.sources:
            found = source()
            if found is None:
                continue
            what, patterns = found
            known = set(self.uav_ids())
            walks, inserted = take_patterns({u: c for u, c in patterns.items() if u in known}, self.positions())
            note = f"; inserted {', '.join(inserted)}, which they miss" if inserted else ""
            self.set_walks(walks, f"Took the patterns of {what} ({len(walks)} UAVs{note}). Edit them below.")
            return
        raise EditError("There are no patterns to take yet: run the simulation until the UAVs repeat their "
                        "tours (Run tab), or plan with the weights first.")

    @_reported
    def shift(self, steps: int) -> None:
        target = self.chosen
        walks = shift(self.walks(), target, steps)
        uav = owner(walks, target)
        self.set_walks(walks, f"Moved {target} {'earlier' if steps < 0 else 'later'} in {uav}'s cycle: "
                              f"{' → '.join(walks[uav])}")

    @_reported
    def move(self) -> None:
        target, uav = self.chosen, str(self.to_uav.value)
        if uav not in self.uav_ids():
            raise EditError("Choose the UAV to move the target to (To UAV).")
        source = owner(self.walks(), target)
        walks = reassign(self.walks(), target, uav, self.positions())
        self.set_walks(walks, f"Moved {target} from {source} to {uav}: {' → '.join(walks[uav])}")
