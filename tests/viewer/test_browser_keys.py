"""Browser tests of the keyboard (Delete, Ctrl+Z, Ctrl+Y, Esc) and of a GeoTIFF given to Load scenario."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.viewer.conftest import wait_for

pytestmark = pytest.mark.browser


def test_keyboard_delete_undo_redo_and_escape(app, open_page) -> None:
    page = open_page(app)
    page.click_scene(app.scene.anchor_point("t-4", above_m=app.scene.frame.marker_m))
    wait_for(lambda: app.session.selected == "t-4", what="t-4 selected by a click")
    # The shortcut presses the button: wait until the page shows it enabled (a person is not that quick).
    wait_for(lambda: page.page.get_by_role("button", name="Delete selected").is_enabled(), what="Delete enabled")
    page.page.keyboard.press("Delete")
    wait_for(lambda: app.session.scenario.get("t-4") is None, what="t-4 deleted by the Delete key")
    # c-2 (a no-flight path to t-4) goes with it; the status says so.
    assert app.session.scenario.get("c-2") is None and app.session.selected is None
    wait_for(lambda: page.page.get_by_role("button", name="Undo").is_enabled(), what="Undo enabled")
    page.page.keyboard.press("Control+z")
    wait_for(lambda: app.session.scenario.get("t-4") is not None, what="t-4 back after Ctrl+Z")
    wait_for(lambda: page.page.get_by_role("button", name="Redo").is_enabled(), what="Redo enabled")
    wait_for(lambda: app.notices.last == "Undone: added t-4, c-2.", what="the status after the undo")
    page.page.keyboard.press("Control+y")
    wait_for(lambda: app.session.scenario.get("t-4") is None, what="t-4 deleted again by Ctrl+Y")
    wait_for(lambda: app.notices.last.startswith("Redone: removed t-4"), what="the status after the redo")
    page.click_scene(app.scene.anchor_point("t-2", above_m=app.scene.frame.marker_m))
    wait_for(lambda: app.session.selected == "t-2", what="t-2 selected")
    page.page.keyboard.press("Escape")
    wait_for(lambda: app.session.selected is None, what="Esc to clear the selection")
    # Keys typed into a field are the field's: Delete in the Name box deletes text, not the feature.
    page.click_scene(app.scene.anchor_point("t-2", above_m=app.scene.frame.marker_m))
    wait_for(lambda: app.session.selected == "t-2", what="t-2 selected again")
    box = page.page.locator("xpath=//*[normalize-space(text())='Name']/following::input[1]")  # viser's label has no for=
    box.click()
    box.press("End")
    box.press("Delete")
    page.page.keyboard.type("Z")  # into the focused box (gone if the feature was deleted)
    # The page sends in order: once the server has the typed letter, a Delete taken as the shortcut would
    # have reached the editor's queue before it (drained here), so the check below waits on no clock.
    def typed_or_deleted() -> bool:
        name = app.properties.widgets.get("name")
        return app.session.scenario.get("t-2") is None or (name is not None and str(name.value).endswith("Z"))

    wait_for(typed_or_deleted, what="the letter typed after Delete")
    app.editor.queue.drain()
    assert app.session.scenario.get("t-2") is not None, "Delete in the Name box deleted the feature"


def test_a_geotiff_given_to_load_scenario_is_named_for_what_it_is(app, open_page, tmp_path: Path) -> None:
    (tmp_path / "dem.tif").write_bytes(b"II*\x00" + bytes(range(256)) * 4)
    page = open_page(app)
    page.tab("Files")
    with page.page.expect_file_chooser() as chooser:
        page.page.get_by_role("button", name="Load scenario").click()
    chooser.value.set_files(str(tmp_path / "dem.tif"))
    wait_for(lambda: "is a GeoTIFF (a DEM), not a scenario" in app.notices.last, what="the message")
    assert "Upload DEM" in app.notices.last and "codec" not in app.notices.last
