"""Who may drive the editor: Origin check, access token, ports and URLs, guarded GUI updates (no browser)."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Callable

import pytest
from websockets.exceptions import InvalidStatus

from colmas_app.cli import main
from colmas_app.errors import ColmasError
from colmas_app.scenario.model import Scenario
from colmas_app.terrain import default_terrain
from colmas_app.viewer.app import ViewerApp
from colmas_app.viewer.security import url_host
from tests.viewer.conftest import wait_for
from tests.viewer.raw_client import open_socket, register, send


def test_websockets_from_other_origins_are_refused_before_the_handshake(app: ViewerApp) -> None:
    for origin in ("http://127.0.0.1:1", "http://evil.example", f"http://evil.example:{app.port}",
                   "null", f"file://127.0.0.1:{app.port}", "http://127.0.0.1:port"):
        with pytest.raises(InvalidStatus) as refused:
            open_socket(app, origin=origin)
        assert refused.value.response.status_code == 403
    assert not app.server.get_clients()
    assert "origin 'http://evil.example' refused" in " ".join(app.guard.refused)
    for origin in (f"http://127.0.0.1:{app.port}", f"http://localhost:{app.port}", f"http://[::1]:{app.port}"):
        with open_socket(app, origin=origin) as ws:
            register(ws, app)


def test_a_token_is_required_of_the_page_and_the_socket_when_set(scenario: Scenario) -> None:
    app = ViewerApp(scenario, default_terrain(), host="127.0.0.1", port=0, token="s3cret-token")
    try:
        base = f"http://127.0.0.1:{app.port}/"
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(base, timeout=10)
        assert refused.value.code == 403 and b"access token" in refused.value.read()
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(base + "?token=wrong", timeout=10)
        with urllib.request.urlopen(app.url, timeout=10) as page:
            assert page.status == 200 and app.url == base + "?token=s3cret-token"
            cookie = page.headers["Set-Cookie"].split(";")[0]
        assert cookie == f"colmas-token-{app.port}=s3cret-token"
        with pytest.raises(InvalidStatus):
            open_socket(app, origin=f"http://127.0.0.1:{app.port}")
        with open_socket(app, origin=f"http://127.0.0.1:{app.port}", headers={"Cookie": cookie}) as ws:
            register(ws, app)
        with open_socket(app, query="?token=s3cret-token") as ws:
            register(ws, app)
    finally:
        app.stop()


def test_a_busy_port_is_an_error_naming_it(scenario: Scenario) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ColmasError, match=f"port {port} on 127.0.0.1 is busy.*--port 0"):
            ViewerApp(scenario, default_terrain(), host="127.0.0.1", port=port)
        assert main(["serve", "--host", "127.0.0.1", "--port", str(port), "--no-autosave"]) == 2


def test_ipv6_loopback_gets_a_valid_url(scenario: Scenario) -> None:
    assert url_host("::1") == "[::1]" and url_host("0.0.0.0") == "localhost" and url_host("10.0.0.2") == "10.0.0.2"
    app = ViewerApp(scenario, default_terrain(), host="::1", port=0)
    try:
        assert app.url == f"http://[::1]:{app.port}/"
        with urllib.request.urlopen(app.url, timeout=10) as page:
            assert page.status == 200
    finally:
        app.stop()


def test_colmas_serve_prints_a_url_that_opens(tmp_path) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "colmas_app.cli", "serve", "--host", "::1", "--port", "0",
                             "--token", "--autosave-dir", str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = ""
        deadline = time.monotonic() + 60
        while "COLMAS Studio: open" not in line and time.monotonic() < deadline:
            line = proc.stdout.readline()
        url = line.split("open ")[1].split(" ")[0]
        assert url.startswith("http://[::1]:") and "/?token=" in url
        with urllib.request.urlopen(url, timeout=10) as page:
            assert page.status == 200
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(url.split("?")[0], timeout=10)
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def test_one_client_cannot_change_the_shared_gui_beyond_an_inputs_value(app: ViewerApp) -> None:
    pressed: list[int] = []
    button = app.server.gui.add_button("Probe")
    button.on_click(lambda _: pressed.append(1))
    probe = app.server.gui.add_dropdown("Probe choice", ("a", "b"), initial_value="a")
    number = app.server.gui.add_number("Probe number", 5.0, min=0.0, max=10.0)
    locked = app.server.gui.add_button("Locked", disabled=True)
    text = app.server.gui.add_text("Probe text", "short")
    locked.on_click(lambda _: pressed.append(99))
    callbacks = list(button._impl.update_cb)
    with open_socket(app, origin=f"http://127.0.0.1:{app.port}") as ws:
        register(ws, app)
        send(ws, "GuiUpdateMessage", uuid=button._impl.uuid, updates={"update_cb": []})
        send(ws, "GuiUpdateMessage", uuid=button._impl.uuid, updates={"removed": True})
        send(ws, "GuiUpdateMessage", uuid=probe._impl.uuid, updates={"value": "<not an option>"})
        send(ws, "GuiUpdateMessage", uuid=number._impl.uuid, updates={"value": 1e308})
        send(ws, "GuiUpdateMessage", uuid=number._impl.uuid, updates={"value": 3.0, "disabled": True})
        send(ws, "GuiUpdateMessage", uuid=locked._impl.uuid, updates={"value": True})
        send(ws, "GuiUpdateMessage", uuid=text._impl.uuid, updates={"value": "x" * 100_000})
        send(ws, "GuiUpdateMessage", uuid=probe._impl.uuid, updates={"value": "b"})  # a real edit, last
        wait_for(lambda: probe.value == "b", what="the legitimate update")
        send(ws, "GuiUpdateMessage", uuid=button._impl.uuid, updates={"value": True})
        wait_for(lambda: pressed, what="the button press")
    assert button._impl.update_cb == callbacks and not button._impl.removed
    assert number.value == 5.0 and not number.disabled and pressed == [1] and text.value == "short"


def test_the_app_guard_replaced_vipers_handlers_in_place(make_app: Callable[[Scenario], ViewerApp],
                                                         scenario: Scenario) -> None:
    from viser import _messages

    app = make_app(scenario)
    handlers = app.server._websock_server._incoming_handlers
    for cls in (_messages.GuiUpdateMessage, _messages.FileTransferStartUpload, _messages.FileTransferPart):
        names = [getattr(h, "__name__", "") for h in handlers[cls]]
        assert names and all(n.startswith("guarded_") for n in names), (cls, names)
