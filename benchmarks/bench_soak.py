"""Soak: the editor running the default scenario live, with browser tabs coming and going; RSS over time.

The editor (a :class:`ViewerApp` on a free loopback port) runs the embedded default scenario as fast
as it can, past its horizon (Keep running), until ``--decisions`` decisions or ``--minutes`` of wall
time. A subprocess plays ``--clients`` tabs: each opens the WebSocket (its own Origin), sends a
camera report, reads everything the server sends for 5–20 s, leaves, and comes back. Every
``--every-s`` seconds this prints the process's RSS, decisions, simulated time and connected tabs;
at the end, the spread of RSS after the warm-up (the goal: within 10 %). Example::

    python benchmarks/bench_soak.py --minutes 3 --every-s 15
    python benchmarks/bench_soak.py --decisions 10000000 --minutes 600 --every-s 60
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import psutil

from colmas_app.viewer.app import serve

CLIENTS = """
import random, sys, threading, time
import msgspec.msgpack, viser
from websockets.sync.client import connect

port, n = int(sys.argv[1]), int(sys.argv[2])
camera = msgspec.msgpack.encode({"type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (0.0, 0.0, 5000.0), "fov": 1.0, "near": 0.1, "far": 1e6, "image_height": 600,
    "image_width": 800, "look_at": (0.0, 0.0, 0.0), "up_direction": (0.0, 0.0, 1.0)})

def tab(i):
    rng = random.Random(i)
    while True:
        try:
            with connect(f"ws://127.0.0.1:{port}/", subprotocols=[f"viser-v{viser.__version__}"],
                         origin=f"http://127.0.0.1:{port}", max_size=None) as ws:
                ws.send(camera)
                stay = time.monotonic() + rng.uniform(5, 20)
                while time.monotonic() < stay:
                    try:
                        ws.recv(timeout=1.0)
                    except TimeoutError:
                        pass
        except Exception as exc:
            print("client", i, type(exc).__name__, exc, flush=True)
        time.sleep(rng.uniform(0.5, 3))

for i in range(n):
    threading.Thread(target=tab, args=(i,), daemon=True).start()
time.sleep(10**6)
"""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--decisions", type=int, default=10_000_000)
    p.add_argument("--minutes", type=float, default=3.0, help="wall-time cap [min] (default 3)")
    p.add_argument("--every-s", type=float, default=60.0, help="seconds between RSS lines (default 60)")
    p.add_argument("--clients", type=int, default=20)
    p.add_argument("--warmup", type=float, default=0.3, help="fraction of the samples counted as warm-up")
    p.add_argument("--visits-kept", type=int, help="visits the live run keeps (default: colmas_app.limits; "
                                                  "a huge number shows the unbounded run for comparison)")
    args = p.parse_args()

    app = serve(None, host="127.0.0.1", port=0)
    me = psutil.Process()
    tabs = subprocess.Popen([sys.executable, "-c", CLIENTS, str(app.port), str(args.clients)])
    try:
        if args.visits_kept is not None:
            app.runner.visits_kept = args.visits_kept
        app.runner.set_speed(None)
        app.runner.set_keep_running(True)
        app.runner.start()
        t0 = time.monotonic()
        rows: list[tuple[float, float, int]] = []
        print(f"{'wall s':>7} {'RSS MB':>8} {'decisions':>12} {'dec/s':>8} {'sim s':>14} {'tabs':>5} "
              f"{'visits kept':>11}", flush=True)
        last_n, last_t = 0, t0
        while True:
            time.sleep(max(0.0, args.every_s - (time.monotonic() - last_t)))
            now = time.monotonic()
            e = app.runner.engine
            n = e.decisions
            rss = me.memory_info().rss / 2**20
            rows.append((now - t0, rss, n))
            print(f"{now - t0:7.0f} {rss:8.1f} {n:12,} {(n - last_n) / (now - last_t):8,.0f} {e.time_s:14,.0f} "
                  f"{len(app.server.get_clients()):5} {len(e.visits):11,}", flush=True)
            last_n, last_t = n, now
            if app.runner.status == "error":
                print("the simulation stopped:", app.runner.message)
                break
            if n >= args.decisions or now - t0 >= args.minutes * 60:
                break
        steady = rows[int(len(rows) * args.warmup):] or rows
        low, high = min(r[1] for r in steady), max(r[1] for r in steady)
        print(f"after warm-up ({len(steady)} samples from {steady[0][0]:.0f} s): RSS {low:.1f}–{high:.1f} MB, "
              f"spread {100 * (high - low) / low:.1f} % (goal ≤ 10 %); {rows[-1][2]:,} decisions in "
              f"{rows[-1][0]:.0f} s")
    finally:
        tabs.terminate()
        tabs.wait(timeout=20)
        app.stop()


if __name__ == "__main__":
    main()
