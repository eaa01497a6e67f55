"""The properties panel's coordinate fields move the selected feature (undoable)."""

from __future__ import annotations

from colmas_app.viewer.app import ViewerApp


def test_coordinates_typed_in_the_properties_panel_move_the_feature(app: ViewerApp) -> None:
    app.session.select("t-2")
    lon0, lat0 = app.session.scenario.target("t-2").position
    assert app.properties.widgets["lon"].value == round(lon0, 7)
    app.properties.widgets["lat"].value = lat0 + 0.01
    assert app.session.scenario.target("t-2").position == (round(lon0, 7), lat0 + 0.01)
    assert "Moved t-2" in app.notices.last
    app.session.undo()
    assert app.session.scenario.target("t-2").position == (lon0, lat0)
    assert app.properties.widgets["lat"].value == round(lat0, 7)  # the fields follow the undo
    app.session.select("c-1")
    assert "lon" not in app.properties.widgets  # constraints have no coordinates
