"""Who may drive the editor: the WebSocket handshake check, the access token, and guards on client messages.

viser serves its page and its WebSocket on one port through ``websockets.asyncio.server.serve`` with
a ``process_request`` hook (its static-file server). :func:`start_viser` builds the ``ViserServer``
with that hook wrapped by a :class:`ConnectionGuard`, which refuses (HTTP 403) before the handshake:

- a WebSocket whose ``Origin`` is another site — any web page the user visits could otherwise open
  the session (allowed: ``http://127.0.0.1:PORT``, ``http://localhost:PORT``, ``http://[::1]:PORT``,
  and, when listening beyond loopback, the address the browser itself asked for);
- any request without the access token when one is required (``?token=…`` in the printed URL, kept
  afterwards in a per-port cookie like Jupyter's).

Once connected, a browser only sends messages; :func:`guard_client_messages` filters those viser
would otherwise apply to the GUI shared by every tab: a GUI update may only change an enabled input's
``value`` (viser ``setattr``\\ s any property, so ``{"update_cb": []}`` removed a button's callbacks
for all), within its options, range and text length; uploads are held to the limits of :mod:`colmas_app.limits`
while they stream (:class:`UploadGuard`).
"""

from __future__ import annotations

import hmac
import http
import ipaddress
import math
import secrets
import socket
import threading
from collections.abc import Callable, Coroutine
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qs, urlsplit

import viser
import websockets.asyncio.server
from viser import _messages
from websockets.asyncio.server import ServerConnection
from websockets.http11 import Request, Response

from colmas_app.errors import ColmasError
from colmas_app.limits import MAX_TEXT_INPUT_CHARS, MAX_UPLOAD_PARTS, MAX_UPLOADS_IN_FLIGHT

__all__ = ["AccessPolicy", "ConnectionGuard", "UploadGuard", "check_port_free", "guard_client_messages",
           "is_loopback", "make_token", "start_viser", "url_host"]

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
_PATCH_LOCK = threading.Lock()
ProcessRequest = Callable[[ServerConnection, Request], Response | None]


def is_loopback(host: str) -> bool:
    """Whether ``host`` only accepts connections from this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def url_host(host: str) -> str:
    """``host`` as it goes in a URL: IPv6 literals in brackets, wildcard binds as ``localhost``."""
    if host in ("0.0.0.0", "::", ""):
        return "localhost"
    try:
        if ipaddress.ip_address(host.strip("[]")).version == 6:
            return f"[{host.strip('[]')}]"
    except ValueError:
        pass
    return host


def make_token() -> str:
    """A fresh random access token (32 URL-safe characters)."""
    return secrets.token_urlsafe(24)


@dataclass(frozen=True)
class AccessPolicy:
    """What the handshake demands."""

    host: str
    """The address the server binds (loopback or not decides which origins are allowed)."""
    token: str | None = None
    """The access token every request must carry; None = no token."""


@dataclass
class ConnectionGuard:
    """The ``process_request`` check in front of viser's own (see the module docstring)."""

    policy: AccessPolicy
    refused: list[str] = field(default_factory=list)
    """Why each refused request was refused, oldest first (the newest 100)."""

    def cookie_name(self, port: int) -> str:
        return f"colmas-token-{port}"

    def wrap(self, inner: ProcessRequest | None) -> ProcessRequest:
        def process_request(connection: ServerConnection, request: Request) -> Response | None:
            port = int(connection.local_address[1])
            reason = self.refusal(request, port)
            if reason is not None:
                self.refused.append(reason)
                del self.refused[:-100]
                return connection.respond(http.HTTPStatus.FORBIDDEN, f"COLMAS Studio: {reason}\n")
            response = inner(connection, request) if inner is not None else None
            token = self.policy.token
            if response is not None and token is not None and _query_token(request) == token:
                response.headers["Set-Cookie"] = (f"{self.cookie_name(port)}={token}; Path=/; HttpOnly; "
                                                  "SameSite=Strict")
            return response

        return process_request

    def refusal(self, request: Request, port: int) -> str | None:
        """Why ``request`` is refused, or None to let it through."""
        is_websocket = request.headers.get("Upgrade", "").lower() == "websocket"
        if is_websocket and not self.origin_allowed(request.headers.get("Origin"), request.headers.get("Host"), port):
            return f"WebSocket from origin {request.headers.get('Origin')!r} refused: only this editor's own page " \
                   "may open its session"
        token = self.policy.token
        if token is not None:
            given = _query_token(request) or _cookie(request, self.cookie_name(port))
            if given is None or not hmac.compare_digest(given.encode(), token.encode()):
                return "this editor needs its access token: open the URL printed by `colmas serve` " \
                       "(it ends in ?token=...)"
        return None

    def origin_allowed(self, origin: str | None, host_header: str | None, port: int) -> bool:
        if origin is None:  # not a browser: browsers always send Origin on a WebSocket
            return True
        parts = urlsplit(origin)
        try:
            origin_port = parts.port
        except ValueError:  # not a number
            return False
        if parts.scheme not in ("http", "https") or origin_port != port:
            return False
        if parts.netloc in {f"{name}:{port}" for name in LOOPBACK_NAMES}:
            return True
        # Beyond loopback the browser names the server as it reached it; the token is required there too.
        return not is_loopback(self.policy.host) and host_header is not None and parts.netloc == host_header


def _query_token(request: Request) -> str | None:
    values = parse_qs(urlsplit(request.path).query).get("token")
    return values[0] if values else None


def _cookie(request: Request, name: str) -> str | None:
    for header in request.headers.get_all("Cookie"):
        for item in header.split(";"):
            key, _, value = item.strip().partition("=")
            if key == name:
                return value
    return None


def check_port_free(host: str, port: int) -> None:
    """Raise ColmasError naming ``port`` when something already listens there (port 0 = any free port)."""
    if port == 0:
        return
    try:
        infos = socket.getaddrinfo(host.strip("[]"), port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise ColmasError(f"--host {host}: not an address of this machine ({exc.strerror})") from exc
    for family, kind, proto, _name, address in infos:
        with socket.socket(family, kind, proto) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as asyncio's server does
            try:
                s.bind(address)
            except OSError as exc:
                raise ColmasError(f"port {port} on {host} is busy ({exc.strerror}): stop what uses it, choose "
                                  "another with --port N, or pass --port 0 for any free port") from exc


def start_viser(host: str, port: int, guard: ConnectionGuard) -> viser.ViserServer:
    """A ViserServer on exactly ``host:port`` whose handshakes go through ``guard``.

    viser calls ``websockets.asyncio.server.serve`` from its server thread while the constructor waits
    for it to bind, so the wrapper is in place only for that call (under a lock). viser moves to the
    next port when one is busy; that is refused here instead (ColmasError naming the port).
    """
    check_port_free(host, port)
    original = websockets.asyncio.server.serve

    def serve(handler: Any, host_: Any, port_: Any, **kwargs: Any) -> Any:
        kwargs["process_request"] = guard.wrap(kwargs.get("process_request"))
        return original(handler, host_, port_, **kwargs)

    with _PATCH_LOCK:
        websockets.asyncio.server.serve = serve  # type: ignore[misc,assignment]
        try:
            server = viser.ViserServer(host=host.strip("[]"), port=port, verbose=False)
        finally:
            websockets.asyncio.server.serve = original  # type: ignore[misc]
    if port != 0 and server.get_port() != port:
        server.stop()
        raise ColmasError(f"port {port} on {host} is busy: choose another with --port N, or pass --port 0")
    return server


# ---------------------------------------------------------------------- client messages
Handler = Callable[[Any, Any], None | Coroutine[Any, Any, None]]


def _replace_handler(server: viser.ViserServer, message_cls: type, original: Handler, guarded: Handler) -> None:
    handlers = server._websock_server._incoming_handlers[message_cls]
    handlers[handlers.index(original)] = guarded


def update_allowed(handle: Any, updates: dict[str, Any]) -> bool:
    """Whether a browser's GUI update may apply: only an enabled input's ``value``, within its options/range."""
    if set(updates) != {"value"}:
        return False
    props = handle._impl.props
    if getattr(props, "disabled", False) or not getattr(props, "visible", True):
        return False
    value = updates["value"]
    if isinstance(value, str) and len(value) > MAX_TEXT_INPUT_CHARS:
        return False
    options = getattr(props, "options", None)
    if isinstance(options, tuple) and not isinstance(handle._impl.value, tuple) and value not in options:
        return False
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        low, high = getattr(props, "min", None), getattr(props, "max", None)
        if not math.isfinite(value) or (low is not None and value < low) or (high is not None and value > high):
            return False
    return True


class UploadGuard:
    """Upload limits applied while a file streams in: refused from the declared size, or as soon as more arrives.

    ``refuse(client_id, text)`` tells the uploading tab. Dropping a transfer frees its buffered parts
    at once (viser only frees them at completion or disconnect).
    """

    def __init__(self, server: viser.ViserServer, refuse: Callable[[int, str], None]) -> None:
        self.server = server
        self.refuse = refuse
        self.limits: dict[str, tuple[str, int]] = {}
        self.refused: list[str] = []
        """Every refusal so far (tests and the benchmark read it)."""

    def limit(self, handle: Any, max_bytes: int, what: str) -> None:
        """Accept at most ``max_bytes`` through the upload button ``handle`` (``what`` names it in messages)."""
        self.limits[handle._impl.uuid] = (what, max_bytes)

    @property
    def transfers(self) -> dict[str, Any]:
        """viser's buffers of the uploads streaming in, by transfer id."""
        return self.server.gui._current_file_upload_states

    def start_refusal(self, client_id: int, message: _messages.FileTransferStartUpload) -> str | None:
        what, max_bytes = self.limits.get(message.source_component_uuid, ("upload", 0))
        name = message.filename
        if message.source_component_uuid not in self.limits:
            return f"{name}: no upload is expected there"
        if message.size_bytes > max_bytes:
            return f"{name}: {message.size_bytes / 2**20:.1f} MB, more than the {max_bytes / 2**20:.0f} MB " \
                   f"accepted for a {what}"
        if message.size_bytes < 0 or not 0 <= message.part_count <= MAX_UPLOAD_PARTS \
                or (message.part_count == 0) != (message.size_bytes == 0):
            return f"{name}: malformed upload ({message.part_count} parts for {message.size_bytes} bytes)"
        busy = sum(1 for s in self.transfers.values() if s["client_id"] == client_id)
        if busy >= MAX_UPLOADS_IN_FLIGHT:
            return f"{name}: {busy} uploads from this tab are still streaming; wait for them to finish"
        return None

    def part_refusal(self, message: _messages.FileTransferPart) -> str | None:
        state = self.transfers.get(message.transfer_uuid)
        if state is None:
            return None
        _what, max_bytes = self.limits.get(message.source_component_uuid or "", ("upload", 0))
        if state["transferred_bytes"] + len(message.content) > min(state["total_bytes"], max_bytes):
            return f"{state['filename']}: more bytes than declared or allowed ({max_bytes / 2**20:.0f} MB)"
        return None

    def _refused(self, client_id: int, text: str, transfer_uuid: str | None = None) -> None:
        if transfer_uuid is not None:
            self.transfers.pop(transfer_uuid, None)
        self.refused.append(text)
        del self.refused[:-100]
        self.refuse(client_id, f"Upload refused: {text}.")


def guard_client_messages(server: viser.ViserServer, uploads: UploadGuard) -> None:
    """Filter the browser messages viser applies to the GUI all tabs share (see the module docstring)."""
    gui = server.gui
    apply_update = gui._handle_gui_updates
    start = gui._handle_file_transfer_start
    part = gui._handle_file_transfer_part

    async def guarded_update(client_id: Any, message: _messages.GuiUpdateMessage) -> None:
        handle = gui._gui_input_handle_from_uuid.get(message.uuid)
        if handle is None or not isinstance(message.updates, dict) or not update_allowed(handle, message.updates):
            return
        await apply_update(client_id, message)

    def guarded_start(client_id: Any, message: _messages.FileTransferStartUpload) -> None:
        reason = uploads.start_refusal(int(client_id), message)
        if reason is not None:
            uploads._refused(int(client_id), reason)
            return
        start(client_id, message)

    def guarded_part(client_id: Any, message: _messages.FileTransferPart) -> None:
        reason = uploads.part_refusal(message)
        if reason is not None:
            uploads._refused(int(client_id), reason, message.transfer_uuid)
            return
        part(client_id, message)

    _replace_handler(server, _messages.GuiUpdateMessage, apply_update, guarded_update)
    _replace_handler(server, _messages.FileTransferStartUpload, start, guarded_start)
    _replace_handler(server, _messages.FileTransferPart, part, guarded_part)
