"""A bare WebSocket client speaking viser's protocol, as a hostile page or program would (no browser)."""

from __future__ import annotations

import time
from typing import Any

import msgspec.msgpack
import viser
from websockets.sync.client import ClientConnection, connect

from colmas_app.viewer.app import ViewerApp

SUBPROTOCOL = f"viser-v{viser.__version__}"


def open_socket(app: ViewerApp, *, origin: str | None = None, query: str = "",
                headers: dict[str, str] | None = None) -> ClientConnection:
    """Open the editor's WebSocket (raises websockets.exceptions.InvalidStatus when refused)."""
    return connect(f"ws://127.0.0.1:{app.port}/{query}", subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
                   origin=origin, additional_headers=headers, max_size=None, open_timeout=10)  # type: ignore[arg-type]


def send(ws: ClientConnection, type_name: str, **fields: Any) -> None:
    ws.send(msgspec.msgpack.encode({"type": type_name, **fields}))


def register(ws: ClientConnection, app: ViewerApp, *, timeout_s: float = 10.0) -> int:
    """Send the first camera report (viser lists a client only after it), return the new client's id."""
    before = set(app.server.get_clients())
    send(ws, "ViewerCameraMessage", wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 1000.0), fov=1.0, near=0.1,
         far=1e5, image_height=600, image_width=800, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0))
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        new = set(app.server.get_clients()) - before
        if new:
            return new.pop()
        time.sleep(0.02)
    raise AssertionError("the raw client was never registered")


def upload(ws: ClientConnection, button: Any, name: str, content: bytes, *, part_bytes: int = 1 << 20,
           declared_bytes: int | None = None, transfer: str = "t-1") -> None:
    """Stream ``content`` to an upload button as the browser does (start, then parts)."""
    parts = [content[i:i + part_bytes] for i in range(0, len(content), part_bytes)]
    send(ws, "FileTransferStartUpload", source_component_uuid=button._impl.uuid, transfer_uuid=transfer,
         filename=name, mime_type="application/octet-stream", part_count=len(parts),
         size_bytes=len(content) if declared_bytes is None else declared_bytes)
    for i, part in enumerate(parts):
        send(ws, "FileTransferPart", source_component_uuid=button._impl.uuid, transfer_uuid=transfer,
             part_index=i, content=part)
