"""A local XYZ tile server for the basemap tests: generated PNG tiles on 127.0.0.1, every request logged.

Tiles are solid colours in a checkerboard ((x + y) even: magenta, odd: cyan), colours the hillshade
never uses, so a screenshot tells draped tiles from the terrain tint. Responses carry
``Access-Control-Allow-Origin: *`` as real tile servers do (the browser fetches them cross-origin).
"""

from __future__ import annotations

import io
import re
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from PIL import Image

__all__ = ["CYAN", "MAGENTA", "TileRequest", "TileServer", "serve_tiles"]

MAGENTA = (230, 20, 230)
CYAN = (20, 210, 210)
_PATH = re.compile(r"^/tiles/(\d+)/(\d+)/(\d+)\.png$")


@dataclass(frozen=True)
class TileRequest:
    path: str
    user_agent: str
    origin: str


@dataclass
class TileServer:
    port: int
    requests: list[TileRequest] = field(default_factory=list)

    @property
    def template(self) -> str:
        return f"http://127.0.0.1:{self.port}/tiles/{{z}}/{{x}}/{{y}}.png"

    def tiles(self) -> set[tuple[int, int, int]]:
        """(z, x, y) of every tile requested so far."""
        out = set()
        for r in list(self.requests):
            m = _PATH.match(r.path)
            if m:
                z, x, y = (int(v) for v in m.groups())
                out.add((z, x, y))
        return out


def _png(rgb: tuple[int, int, int]) -> bytes:
    buf = io.BytesIO()
    Image.new("RGB", (256, 256), rgb).save(buf, format="PNG")
    return buf.getvalue()


def serve_tiles() -> Iterator[TileServer]:
    """Run a tile server on a free port until the generator is closed."""
    pngs = {0: _png(MAGENTA), 1: _png(CYAN)}
    state = TileServer(port=0)

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 (http.server's name)
            state.requests.append(TileRequest(self.path, self.headers.get("User-Agent", ""),
                                              self.headers.get("Origin", "")))
            m = _PATH.match(self.path)
            if m is None:
                self.send_error(404)
                return
            _, x, y = (int(v) for v in m.groups())
            body = pngs[(x + y) % 2]
            self.send_response(200)
            self.send_header("Content-Type", "image/png")
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Access-Control-Allow-Origin", "*")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: object) -> None:
            pass

    httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    httpd.daemon_threads = True
    state.port = httpd.server_address[1]
    thread = threading.Thread(target=httpd.serve_forever, name="tile-server", daemon=True)
    thread.start()
    try:
        yield state
    finally:
        httpd.shutdown()
        httpd.server_close()
        thread.join(timeout=5)
