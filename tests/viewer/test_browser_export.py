"""Browser test of the flight-controller exports: .plan and KML downloads from the Files tab that parse."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from colmas_app.export.kml import KML_NS
from tests.viewer.conftest import wait_for

pytestmark = pytest.mark.browser


def test_plan_and_kml_downloads_parse(app, open_page) -> None:
    page = open_page(app)
    page.tab("Files")
    page.page.get_by_role("button", name="Export QGroundControl plans").click()
    wait_for(lambda: "No pattern yet" in app.notices.last, what="the refusal before any pattern")
    app.runner.step(40_000.0)
    downloads: list = []
    page.page.on("download", downloads.append)  # one download per UAV
    page.page.get_by_role("button", name="Export QGroundControl plans").click()
    # Playwright delivers events while it runs a call: poll with its own wait.
    wait_for(lambda: page.page.wait_for_timeout(50) or len(downloads) == 2, timeout_s=20, what="two .plan downloads")
    names = sorted(d.suggested_filename for d in downloads)
    assert names == ["u-1.plan", "u-2.plan"]
    for d in downloads:
        doc = json.loads(Path(d.path()).read_text())
        assert doc["fileType"] == "Plan" and doc["mission"]["items"][0]["command"] == 22
        assert doc["mission"]["items"][-1]["command"] == 177
    with page.page.expect_download(timeout=20_000) as info:
        page.page.get_by_role("button", name="Export KML").click()
    assert info.value.suggested_filename == "patrol.kml"
    root = ET.parse(info.value.path()).getroot()
    lines = list(root.iter(f"{{{KML_NS}}}LineString"))
    assert len(lines) == 2
