"""Memory of the editor's server during and after a large upload: resident set before, peak during, after.

The server runs in a subprocess (``colmas_app.viewer.app.serve`` from ``--checkout``, default this
one); this script plays the browser over a raw WebSocket (viser's protocol: a start message, then
parts of ``--part-mb``) and samples the server's RSS every 20 ms. Cases:

- ``honest``: the upload declares its true size (what a browser does), to the Load scenario button;
- ``lying``: it declares 1 KB, then streams the whole size anyway;
- ``dem``: an honest upload to the Upload DEM button.

Run it against the main branch's checkout too (``--checkout /path/to/main``) for the figures before
the streaming limits. Example::

    python benchmarks/bench_upload.py --mb 300
    python benchmarks/bench_upload.py --mb 300 --checkout ../main
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import msgspec.msgpack
import psutil
import viser
from websockets.sync.client import connect

SERVER = """
import sys, time
from colmas_app.viewer.app import serve
app = serve(None, host="127.0.0.1", port=0)
print("PORT", app.port, app.files.load._impl.uuid, app.files.dem._impl.uuid, flush=True)
time.sleep(3600)
"""


def _send(ws: object, type_name: str, **fields: object) -> None:
    ws.send(msgspec.msgpack.encode({"type": type_name, **fields}))  # type: ignore[attr-defined]


def _rss_mb(proc: psutil.Process) -> float:
    return float(proc.memory_info().rss) / 2**20


def run_case(checkout: Path, case: str, size_mb: int, part_mb: float) -> tuple[float, float, float, float]:
    """(before, peak during, after 3 s, wall seconds of the upload) for one case on a fresh server."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    proc = subprocess.Popen([sys.executable, "-c", SERVER], stdout=subprocess.PIPE, text=True, env=env,
                            cwd=str(checkout))
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        while not line.startswith("PORT"):
            line = proc.stdout.readline()
        _, port, load_uuid, dem_uuid = line.split()
        server = psutil.Process(proc.pid)
        origin = f"http://127.0.0.1:{port}"
        with connect(f"ws://127.0.0.1:{port}/", subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
                     origin=origin, max_size=None) as ws:  # type: ignore[arg-type]
            _send(ws, "ViewerCameraMessage", wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 1000.0), fov=1.0,
                  near=0.1, far=1e5, image_height=600, image_width=800, look_at=(0.0, 0.0, 0.0),
                  up_direction=(0.0, 0.0, 1.0))
            time.sleep(2.0)
            before = _rss_mb(server)
            peak = [before]
            done = threading.Event()

            def sample() -> None:
                while not done.is_set():
                    peak[0] = max(peak[0], _rss_mb(server))
                    time.sleep(0.02)

            sampler = threading.Thread(target=sample, daemon=True)
            sampler.start()
            part = int(part_mb * 2**20)
            total = size_mb * 2**20
            n = -(-total // part)
            uuid = dem_uuid if case == "dem" else load_uuid
            t0 = time.perf_counter()
            _send(ws, "FileTransferStartUpload", source_component_uuid=uuid, transfer_uuid="bench",
                  filename="big.geojson" if case != "dem" else "big.tif", mime_type="application/octet-stream",
                  part_count=n, size_bytes=1024 if case == "lying" else total)
            chunk = b"\x20" * part
            for i in range(n):
                body = chunk if i < n - 1 else chunk[:total - part * (n - 1)]
                _send(ws, "FileTransferPart", source_component_uuid=uuid, transfer_uuid="bench", part_index=i,
                      content=body)
            wall = time.perf_counter() - t0
            time.sleep(3.0)  # the server finishes reading, refuses, lets go
            done.set()
            sampler.join()
            after = _rss_mb(server)
        return before, peak[0], after, wall
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mb", type=int, default=300, help="upload size [MB] (default 300)")
    p.add_argument("--part-mb", type=float, default=1.0, help="part size [MB] (default 1)")
    p.add_argument("--checkout", type=Path, default=Path(__file__).resolve().parents[1],
                   help="the project checkout whose server to run (default: this one)")
    p.add_argument("--cases", default="honest,lying,dem")
    args = p.parse_args()
    print(f"server from {args.checkout}; {args.mb} MB upload in {args.part_mb:g} MB parts; RSS of the server [MB]")
    print(f"{'case':8} {'before':>8} {'peak':>8} {'after':>8} {'peak-before':>12} {'after-before':>13} {'send s':>7}")
    for case in args.cases.split(","):
        before, peak, after, wall = run_case(args.checkout, case, args.mb, args.part_mb)
        print(f"{case:8} {before:8.0f} {peak:8.0f} {after:8.0f} {peak - before:12.0f} {after - before:13.0f} "
              f"{wall:7.1f}", flush=True)


if __name__ == "__main__":
    main()
