"""In Chromium: another site cannot open the editor's session; hostile names render as text; run errors show."""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import pytest
import viser

from colmas_app.scenario.geojson_io import scenario_from_dict
from colmas_app.scenario.model import Scenario
from colmas_app.terrain import default_terrain
from colmas_app.viewer.app import ViewerApp
from tests.conftest import point_feature
from tests.viewer.conftest import wait_for

IMG = '<img src=x onerror="window.__xss=(window.__xss||0)+1">'
IFRAME = '<iframe srcdoc="<script>parent.__xss=(parent.__xss||0)+1</script>"></iframe>'


@pytest.fixture
def other_site() -> Iterator[Callable[[str], str]]:
    """A web page on another local port (another origin), as any site the user visits could serve."""
    pages: dict[str, bytes] = {}

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 (http.server's name)
            body = pages.get(self.path, b"")
            self.send_response(200 if body else 404)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *_: Any) -> None:
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()

    def publish(html: str) -> str:
        pages["/page.html"] = html.encode()
        return f"http://127.0.0.1:{server.server_address[1]}/page.html"

    yield publish
    server.shutdown()
    server.server_close()


def test_a_page_from_another_origin_cannot_open_the_session(app: ViewerApp, open_page: Any, browser: Any,
                                                             other_site: Callable[[str], str]) -> None:
    url = other_site(f"""<!doctype html><title>waiting</title><script>
      const results = [];
      for (const host of ["127.0.0.1", "localhost"]) {{
        const ws = new WebSocket("ws://" + host + ":{app.port}/", ["viser-v{viser.__version__}"]);
        ws.onopen = () => {{ results.push("open"); document.title = results.join(","); }};
        ws.onclose = () => {{ results.push("refused"); document.title = results.join(","); }};
      }}
    </script>""")
    evil = browser.new_page()
    try:
        evil.goto(url)
        evil.wait_for_function("document.title.split(',').length == 2", timeout=20_000)
        assert evil.title() == "refused,refused"
    finally:
        evil.close()
    other_origin = url.rsplit("/", 1)[0]
    assert sum(other_origin in r for r in app.guard.refused) == 2 and not app.server.get_clients()
    page = open_page(app)  # the editor's own page still connects and works
    page.tab("Run")
    page.page.get_by_role("button", name="Step").click()
    wait_for(lambda: app.runner.engine.decisions > 0, what="a step from the editor's own page")


def _hostile_doc() -> dict[str, Any]:
    return {"type": "FeatureCollection", "colmas": {"schema": 1, "name": "hostile"},
            "features": [point_feature("t-1", "target", 0, 0),
                         {**point_feature("x-1", IFRAME, 100, 0)},
                         {**point_feature("x-2", IMG, 200, 0)}]}


def test_hostile_file_names_and_kinds_render_as_text_and_run_nothing(app: ViewerApp, open_page: Any) -> None:
    page = open_page(app)
    page.tab("Files")
    name = f'{IMG}{IFRAME}.geojson'
    with page.page.expect_file_chooser() as chooser:
        page.page.get_by_role("button", name="Load scenario").click()
    chooser.value.set_files({"name": name, "mimeType": "application/json",
                             "buffer": json.dumps(_hostile_doc()).encode()})
    page.page.get_by_text("was not loaded").first.wait_for(timeout=20_000)
    page.page.get_by_text("COLMAS").first.wait_for(timeout=20_000)  # the refusal's notification
    body = page.page.inner_text("body")
    assert IMG in body and IFRAME.split(">")[0] in body  # the payloads shown literally ...
    assert "&#60;" not in body and "&#" not in body  # ... not as escape codes
    assert page.page.evaluate("window.__xss") is None  # ... and nothing ran
    assert page.page.locator("iframe").count() == 0 and page.page.locator("img[src=x]").count() == 0
    assert "x-1" in app.files.report.content and app.session.scenario.settings.name != "hostile"


def test_a_hostile_feature_id_in_a_loaded_scenario_renders_as_text(make_app: Callable[[Scenario], ViewerApp],
                                                                   open_page: Any) -> None:
    doc = {"type": "FeatureCollection", "colmas": {"schema": 1, "name": "ids"},
           "features": [point_feature(IMG, "target", -1000, 0), point_feature("t-2", "target", 1000, 0),
                        point_feature("u-1", "uav", 0, 0, speed_mps=20)]}
    app = make_app(scenario_from_dict(doc))
    page = open_page(app)
    app.session.select(IMG)
    wait_for(lambda: IMG in page.page.inner_text("body"), what="the id shown as text")
    app.notices.show(f"Deleted {IMG} (and the constraints naming it).")
    wait_for(lambda: f"Deleted {IMG}" in page.page.inner_text("body"), what="the status line")
    assert page.page.evaluate("window.__xss") is None and page.page.locator("img[src=x]").count() == 0


def test_a_stalled_simulation_is_shown_and_reset_recovers(make_app: Callable[[Scenario], ViewerApp],
                                                          open_page: Any) -> None:
    doc = {"type": "FeatureCollection", "colmas": {"schema": 1, "name": "stalls"},
           "features": [point_feature("t-1", "target", 500, 0), point_feature("t-2", "target", -500, 0),
                        point_feature("u-1", "uav", 0, 0, speed_mps=20)]}
    app = make_app(scenario_from_dict(doc))
    # validation refuses the known causes (co-located targets): make the engine's watchdog see any run as stalled
    app.runner.engine.watchdog.max_decisions, app.runner.engine.watchdog.min_step_s = 50, 1e9
    page = open_page(app)
    page.tab("Run")
    page.page.get_by_role("button", name="Start").click()
    page.page.get_by_text("Simulation stopped", exact=True).wait_for(timeout=30_000)  # the notification
    assert "the simulation stalled" in page.page.inner_text("body")
    assert "the simulation stalled" in app.notices.last
    page.page.get_by_role("button", name="Reset").click()
    page.page.get_by_role("dialog").get_by_role("button", name="Reset").click()  # it asks first
    wait_for(lambda: app.runner.status == "idle" and app.runner.engine.time_s == 0.0, what="the reset")


def test_with_a_token_the_printed_url_opens_the_editor_and_the_bare_address_does_not(
        scenario: Scenario, browser: Any) -> None:
    app = ViewerApp(scenario, default_terrain(), host="127.0.0.1", port=0, token="tok-123")
    page = browser.new_page()
    try:
        bare = page.goto(f"http://127.0.0.1:{app.port}/")
        assert bare is not None and bare.status == 403 and "access token" in page.inner_text("body")
        page.goto(app.url)  # ?token=...: the page loads, its WebSocket carries the cookie
        page.wait_for_selector("canvas", timeout=20_000)
        wait_for(lambda: app.server.get_clients(), what="the client with the token")
    finally:
        page.close()
        app.stop()
