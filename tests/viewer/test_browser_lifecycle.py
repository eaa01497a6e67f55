"""Browser tests of the scenario lifecycle: New then adding features, importing points, a DEM of another place."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.viewer.conftest import wait_for

pytestmark = pytest.mark.browser


def _upload(page, button: str, path: Path) -> None:
    with page.page.expect_file_chooser() as chooser:
        page.page.get_by_role("button", name=button).click()
    chooser.value.set_files(str(path))


def _ground(app, dx_m: float, dy_m: float) -> np.ndarray:
    t = app.scene.terrain
    return app.scene.frame.ground(t.width_m / 2 + dx_m, t.height_m / 2 + dy_m)


def test_new_scenario_then_adding_features(app, open_page, tmp_path) -> None:
    page = open_page(app)
    page.page.get_by_text("Scenario", exact=True).click()  # open the folder
    page.page.get_by_role("button", name="New scenario").click()
    wait_for(lambda: not app.session.scenario.features, what="an empty scenario")
    wait_for(lambda: "Undo brings them back" in app.notices.last, what="the notice")
    assert app.runner.status == "idle"
    page.choose("Mode", "add UAV")
    wait_for(lambda: app.editor.mode.value == "add UAV", what="the mode on the server")
    page.click_scene(_ground(app, -1000.0, 0.0))
    wait_for(lambda: len(app.session.scenario.uavs) == 1, what="a UAV")
    assert app.session.scenario.uavs[0].id == "u-1"
    # Targets from a CSV file, into the current scenario.
    t = app.scene.terrain
    rows = ["name,lat,lon"] + [f"spot {i},{lat:.6f},{lon:.6f}" for i, (lon, lat) in enumerate(
        t.to_lonlat(t.width_m / 2 + dx, t.height_m / 2 + dy) for dx, dy in ((2000, 0), (0, 2000), (-2000, -2000)))]
    (tmp_path / "spots.csv").write_text("\n".join(rows) + "\n")
    _upload(page, "Import points (CSV / GeoJSON)", tmp_path / "spots.csv")
    wait_for(lambda: len(app.session.scenario.targets) == 3, what="three imported targets")
    assert [x.name for x in app.session.scenario.targets] == ["spot 0", "spot 1", "spot 2"]
    wait_for(lambda: "Imported 3 targets from spots.csv" in app.notices.last, what="the notice")
    wait_for(lambda: app.session.valid and app.runner.scenario == app.session.scenario, what="the runner to take it")


def _write_far_dem(path: Path) -> None:
    """A 150 x 130 GeoTIFF (EPSG:4326, 0.001 deg cells: ~11 x 14 km) of a valley in the Alps, far from the default map."""
    import rasterio
    from rasterio.transform import from_origin

    y, x = np.mgrid[0:130, 0:150]
    z = (1200 + 600 * np.exp(-((x - 75) ** 2 + (y - 65) ** 2) / 3000.0)).astype("float32")
    with rasterio.open(path, "w", driver="GTiff", width=150, height=130, count=1, dtype="float32", crs="EPSG:4326",
                       transform=from_origin(7.00, 46.10, 0.001, 0.001)) as dst:
        dst.write(z[None])


def test_dem_of_another_place_then_moving_the_scenario_there(app, open_page, tmp_path) -> None:
    before = app.session.scenario
    old = app.session.terrain

    def metres(s, a: str, b: str, terrain) -> float:
        pa, pb = (np.array(terrain.to_xy(*s.get(f).position)) for f in (a, b))
        return float(np.hypot(*(pa - pb)))

    _write_far_dem(tmp_path / "alps.tif")
    page = open_page(app)
    page.tab("Files")
    _upload(page, "Upload DEM (GeoTIFF)", tmp_path / "alps.tif")
    wait_for(lambda: app.session.terrain is not old, timeout_s=30, what="the new terrain")
    dialog = page.page.get_by_role("dialog")
    dialog.get_by_text("lie outside the new terrain").wait_for(timeout=20_000)
    dialog.get_by_role("button", name="Move the features here (same layout)").click()
    wait_for(lambda: app.session.scenario.targets[0].position != before.targets[0].position, what="the move")
    new = app.session.terrain
    moved = app.session.scenario
    assert {f.id for f in moved.features} == {f.id for f in before.features}
    for a, b in (("t-1", "t-3"), ("u-1", "t-2")):
        assert metres(moved, a, b, new) == pytest.approx(metres(before, a, b, old), rel=0.01)
    wait_for(lambda: app.session.valid, what="a valid scenario on the new terrain")
    # Every tab's camera now looks at the moved features, on the new map.
    cam = page.client.camera
    look = np.asarray(app.server.initial_camera.look_at)
    wait_for(lambda: np.allclose(cam.look_at, look, atol=1.0), what="the tab's camera reframed")
    x, y = app.scene.frame.scene_to_xy(float(look[0]), float(look[1]))
    assert new.contains_xy(x, y)
    page.page.get_by_text("Moved 11 features onto the new terrain").first.wait_for(timeout=20_000)
