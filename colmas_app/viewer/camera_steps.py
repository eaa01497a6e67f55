"""Camera steps: zoom, rotate and tilt the view by fixed amounts (viser exposes no orbit speed).

viser 1.1.1's client mounts camera-controls with fixed settings (``client/src/CameraControls.tsx``:
``dollySpeed={0.3}``, ``smoothTime={0.05}``, no ``azimuthRotateSpeed``/``polarRotateSpeed``, so
camera-controls' default rotate speed 1.0) and no server message changes them; the server can only
set the camera's pose (``client.camera.position``/``look_at``/``up_direction``). So instead of an
orbit-speed setting the Map tab offers steps a person can count: zoom in / out by a factor of 2,
rotate 45° about the point looked at, tilt 15° up or down. The step applies to the tab that
clicked. (The client's own arrow keys also rotate it, and W/A/S/D move it.)
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import viser

from colmas_app.viewer.messages import Notices
from colmas_app.viewer.scene import MapScene

__all__ = ["STEPS", "CameraSteps", "Step", "stepped_view"]

Step = Literal["zoom in", "zoom out", "rotate left", "rotate right", "tilt up", "tilt down"]
STEPS: tuple[Step, ...] = ("zoom in", "zoom out", "rotate left", "rotate right", "tilt up", "tilt down")
ZOOM_FACTOR = 2.0
ROTATE_DEG = 45.0
TILT_DEG = 15.0
MIN_ELEVATION_DEG = 5.0
MAX_ELEVATION_DEG = 89.5
"""Tilt limits: the camera's angle above the horizontal seen from the point it looks at."""

Vec3 = tuple[float, float, float]


def stepped_view(position: Vec3, look_at: Vec3, step: Step, *, min_distance_m: float,
                 max_distance_m: float) -> Vec3:
    """The camera position after one step, looking at the same point with +z up."""
    p, c = np.asarray(position, dtype=np.float64), np.asarray(look_at, dtype=np.float64)
    v = p - c
    r = float(np.linalg.norm(v))
    azimuth = math.atan2(v[1], v[0])
    elevation = math.asin(max(-1.0, min(1.0, v[2] / r))) if r > 0 else math.radians(45.0)
    if step == "zoom in":
        r /= ZOOM_FACTOR
    elif step == "zoom out":
        r *= ZOOM_FACTOR
    elif step in ("rotate left", "rotate right"):
        azimuth += math.radians(ROTATE_DEG if step == "rotate left" else -ROTATE_DEG)
    else:
        elevation += math.radians(TILT_DEG if step == "tilt up" else -TILT_DEG)
    r = min(max(r, min_distance_m), max_distance_m)
    elevation = min(max(elevation, math.radians(MIN_ELEVATION_DEG)), math.radians(MAX_ELEVATION_DEG))
    out = c + r * np.array([math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
                            math.sin(elevation)])
    return float(out[0]), float(out[1]), float(out[2])


class CameraSteps:
    """Two button groups in the Map tab: zoom and rotate, tilt."""

    def __init__(self, server: viser.ViserServer, scene: MapScene, notices: Notices) -> None:
        self.map = scene
        gui = server.gui
        with gui.add_folder("Camera steps"):
            self.zoom = gui.add_button_group("Zoom", ("zoom in", "zoom out"), hint="Halve or double the distance")
            self.rotate = gui.add_button_group("Rotate", ("rotate left", "rotate right"),
                                               hint=f"Turn {ROTATE_DEG:.0f}° about the point looked at")
            self.tilt = gui.add_button_group("Tilt", ("tilt up", "tilt down"), hint=f"{TILT_DEG:.0f}° steps")
        for group in (self.zoom, self.rotate, self.tilt):
            group.on_click(notices.guard(self._clicked))

    def _clicked(self, event: viser.GuiEvent) -> None:
        if event.client is not None:
            self.apply(event.client, event.target.value)

    def apply(self, client: viser.ClientHandle, step: Step) -> None:
        """Move ``client``'s camera by one step."""
        cam = client.camera
        extent = self.map.frame.extent_m
        position = stepped_view(tuple(cam.position), tuple(cam.look_at), step,  # type: ignore[arg-type]
                                min_distance_m=0.01 * extent, max_distance_m=3.0 * extent)
        look_at = tuple(float(v) for v in cam.look_at)
        with client.atomic():  # position first: viser's position setter shifts look_at along with it
            cam.up_direction = (0.0, 0.0, 1.0)
            cam.position = position
            cam.look_at = look_at  # type: ignore[assignment]
