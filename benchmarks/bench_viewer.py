"""Benchmark the live viewer: browser frame rate and GUI latency, idle and during a full-speed run.

Serves the embedded default scenario (``--uavs 0``) or one built on the default terrain (targets and
UAV starts from a seeded RNG in a 16 km square around its centre, three no-flight zones) with
:class:`colmas_app.viewer.app.ViewerApp`, connects a headless Debian Chromium, and prints:
  - the page's frame rate idle, and the latency from a click on a GUI button in the page to the
    server's handler (median of several clicks), idle;
  - the server-side cost of pushing one snapshot into the scene (``SnapshotPump.push``: UAV poses,
    target idleness colours, trails, patterns, status and plot, inside ``server.atomic()``), as
    milliseconds per push and the update rate that cost alone would allow;
  - the update rate reached while the simulation runs as fast as possible, with a headless Debian
    Chromium connected (``--no-browser`` to skip it), and the simulated seconds per wall second;
  - the browser's frame rate and the GUI click latency meanwhile (software WebGL here: a GPU does far
    better). Goals: >= 20 fps and <= 300 ms at the default scenario while running; >= 10 fps at 50/500.

    python benchmarks/bench_viewer.py [--uavs 50] [--targets 500] [--seconds 8] [--no-browser] [--detail high]
    python benchmarks/bench_viewer.py --uavs 0        # the default scenario
    python benchmarks/bench_viewer.py --uavs 0 --compare before,medium   # drawings in turns, one run
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from colmas_app.scenario.model import PALETTE, Scenario, Settings, SimulationSettings, Target, Uav, Zone
from colmas_app.terrain import default_terrain
from colmas_app.viewer import scene as scene_module
from colmas_app.viewer.app import ViewerApp, open_scenario_for_viewer
from colmas_app.viewer.terrain_mesh import DEFAULT_DETAIL, DETAIL_LEVELS

MARKER_SUBDIVISIONS = scene_module.marker_subdivisions

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--disable-quic"]
FPS_JS = """() => new Promise(res => { let n = 0; const t0 = performance.now();
  function f() { n++; if (performance.now() - t0 < 2000) requestAnimationFrame(f); else res(n / 2); }
  requestAnimationFrame(f); })"""


def build_scenario(n_uavs: int, n_targets: int, seed: int = 5) -> Scenario:
    t = default_terrain()
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    cx, cy = t.width_m / 2, t.height_m / 2
    zones_xy = [(cx - 4000, cy + 3000, 900.0), (cx + 3500, cy - 2500, 1100.0), (cx + 500, cy + 5500, 700.0)]

    def free_points(n: int) -> np.ndarray:
        pts: list[np.ndarray] = []
        while len(pts) < n:
            p = np.array([cx, cy]) + rng.uniform(-8000, 8000, size=2)
            clear = all(np.hypot(p[0] - zx, p[1] - zy) > r + 100 for zx, zy, r in zones_xy)
            # Targets closer than the visit radius (50 m) are a validation problem, and the run would refuse.
            if clear and all(np.hypot(*(p - q)) > 120.0 for q in pts):
                pts.append(p)
        return np.array(pts)

    def lonlat(p: np.ndarray) -> tuple[float, float]:
        lon, lat = t.to_lonlat(float(p[0]), float(p[1]))
        return float(lon), float(lat)

    targets = tuple(Target(id=f"t-{i + 1}", position=lonlat(p)) for i, p in enumerate(free_points(n_targets)))
    uavs = tuple(Uav(id=f"u-{i + 1}", position=lonlat(p), colour=PALETTE[i % len(PALETTE)])
                 for i, p in enumerate(free_points(n_uavs)))
    zones = tuple(Zone(id=f"nfz-{i + 1}", kind="no_flight_zone", centre=lonlat(np.array([x, y])), radius_m=r)
                  for i, (x, y, r) in enumerate(zones_xy))
    settings = Settings(name=f"bench {n_uavs} UAVs {n_targets} targets", simulation=SimulationSettings(seed=seed))
    return Scenario(settings=settings, targets=targets, uavs=uavs, zones=zones)


def click_latency_ms(app: ViewerApp, page: object, clicks: int = 5) -> list[float]:
    """Milliseconds from a click on a GUI button in the page to the server running its handler."""
    import threading

    fired = threading.Event()
    stamp: list[float] = []
    button = app.server.gui.add_button("bench ping")

    @button.on_click
    def _(_: object) -> None:
        stamp.append(time.perf_counter())
        fired.set()

    locator = page.get_by_role("button", name="bench ping")  # type: ignore[attr-defined]
    locator.wait_for(timeout=30_000)
    out = []
    for _ in range(clicks):
        fired.clear()
        t0 = time.perf_counter()
        locator.click(timeout=30_000)
        if not fired.wait(30.0):
            out.append(float("inf"))
            continue
        out.append(1000.0 * (stamp[-1] - t0))
        time.sleep(0.2)
    button.remove()
    return out


def draw_as(app: ViewerApp, profile: str) -> None:
    """Draw the map at a terrain detail level, or as before the detail setting and marker budget ("before":
    257 vertices per side, 320-face target spheres whatever their number)."""
    scene_module.marker_subdivisions = (lambda n: 2) if profile == "before" else MARKER_SUBDIVISIONS
    with app.pump.lock:
        app.scene.set_detail(DETAIL_LEVELS["high" if profile == "before" else profile])
        app.scene.redraw()  # the target markers are re-made with the profile's subdivisions


def push_cost_ms(app: ViewerApp, frames: int) -> list[float]:
    """Wall milliseconds of SnapshotPump.push for snapshots taken while the run advances."""
    out = []
    for _ in range(frames):
        app.runner.step(120.0)
        snap = app.runner.snapshot()
        t0 = time.perf_counter()
        app.pump.push(snap)
        out.append(1000.0 * (time.perf_counter() - t0))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uavs", type=int, default=50, help="0: the embedded default scenario")
    ap.add_argument("--targets", type=int, default=500)
    ap.add_argument("--seconds", type=float, default=8.0, help="wall seconds of the full-speed run")
    ap.add_argument("--no-browser", action="store_true")
    ap.add_argument("--hz", type=float, default=1.0, help="the live scene update rate [1/s] (the Map panel default: 1)")
    ap.add_argument("--detail", choices=tuple(DETAIL_LEVELS), default=DEFAULT_DETAIL,
                    help="the Map panel's terrain detail (high: the mesh drawn before the setting existed)")
    ap.add_argument("--compare", default="", help="comma-separated detail levels (or 'before': the drawing before "
                                                   "the detail setting) measured in turns during one run, e.g. before,medium")
    ap.add_argument("--rounds", type=int, default=3, help="turns of each level with --compare")
    args = ap.parse_args()
    for lv in filter(None, args.compare.split(",")):
        if lv not in (*DETAIL_LEVELS, "before"):
            ap.error(f"--compare: unknown profile {lv!r} (choose from before, {', '.join(DETAIL_LEVELS)})")

    t0 = time.perf_counter()
    if args.uavs > 0:
        scenario, terrain = build_scenario(args.uavs, args.targets), default_terrain()
    else:
        scenario, terrain = open_scenario_for_viewer(None)
    app = ViewerApp(scenario, terrain, port=0, update_hz=args.hz)
    app.map_panel.detail.value = args.detail
    app.scene.set_detail(DETAIL_LEVELS[args.detail])
    print(f"viewer up in {time.perf_counter() - t0:.1f} s: {len(scenario.uavs)} UAVs, {len(scenario.targets)} targets, "
          f"{len(app.session.problems)} validation problems, terrain detail {args.detail}")
    browser = page = pw = None
    try:
        if not args.no_browser and CHROMIUM.exists():
            from playwright.sync_api import sync_playwright

            pw = sync_playwright().start()
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1200, "height": 760})
            page.goto(f"http://127.0.0.1:{app.port}/")
            page.wait_for_selector("canvas", timeout=30_000)
            while not app.server.get_clients():
                time.sleep(0.05)
            print("headless Chromium connected")
            time.sleep(2.0)
            print(f"idle: {page.evaluate(FPS_JS):.1f} fps, GUI click -> handler median "
                  f"{statistics.median(click_latency_ms(app, page)):.0f} ms")
        else:
            print("no browser connected (server-side cost only)")

        costs = push_cost_ms(app, 40)[5:]
        med = statistics.median(costs)
        print(f"push one snapshot into the scene: median {med:.2f} ms, p90 {np.percentile(costs, 90):.2f} ms "
              f"-> {1000.0 / med:.0f} updates/s possible on the server side")

        app.runner.reset()
        app.run_panel.keep_running.value = True  # the run would pause itself at its horizon or on convergence
        app.runner.set_speed(None)
        frames0, busy0, offers0 = app.pump.frames, app.pump.busy_s, app.pump.offers
        sim0, w0 = app.runner.snapshot().time_s, time.perf_counter()
        app.runner.start()
        time.sleep(1.0)
        # Each level's (fps, latency) samples; with --compare, the levels take turns (one round after another),
        # so a change of the shared CPU's load hits them alike.
        levels = args.compare.split(",") if args.compare else [args.detail]
        seen: dict[str, list[tuple[float, float]]] = {lv: [] for lv in levels}
        for _ in range(args.rounds if args.compare and page is not None else int(page is not None)):
            for lv in levels:
                if args.compare:
                    draw_as(app, lv)
                    time.sleep(1.5)  # the browser parses the new meshes
                fps = page.evaluate(FPS_JS)
                seen[lv].append((fps, statistics.median(click_latency_ms(app, page, 3 if args.compare else 5))))
        time.sleep(max(0.0, args.seconds - (time.perf_counter() - w0)))
        app.runner.pause()
        wall = time.perf_counter() - w0
        frames = app.pump.frames - frames0
        snap = app.runner.snapshot()
        print(f"full-speed run, {wall:.1f} s: {frames / wall:.1f} scene updates/s (rate {args.hz:g}/s), "
              f"{1000.0 * (app.pump.busy_s - busy0) / max(frames, 1):.1f} ms each on the server, "
              f"{(snap.time_s - sim0) / wall:,.0f} simulated s per wall s, {snap.decisions} decisions; "
              f"the runner offered {(app.pump.offers - offers0) / wall:.1f} snapshots/s")
        for lv, samples in seen.items():
            if samples:
                rates, waits = [f for f, _ in samples], [w for _, w in samples]
                print(f"browser frame rate meanwhile, drawing {lv}: {statistics.median(rates):.1f} fps "
                      f"[{min(rates):.1f}-{max(rates):.1f}] (software WebGL), GUI click -> handler median "
                      f"{statistics.median(waits):.0f} ms [{min(waits):.0f}-{max(waits):.0f}], {len(samples)} rounds")
    finally:
        if browser is not None:
            browser.close()
        if pw is not None:
            pw.stop()
        app.stop()


if __name__ == "__main__":
    main()
