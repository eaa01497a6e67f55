"""Peak memory and wall time of ``colmas validate`` against the number of targets (issue 9: must grow linearly).

Each size runs in a fresh subprocess (``colmas_app.cli.main(["validate", file])``) on a generated
scenario: N static targets and 5 UAVs drawn from a seeded RNG over the default terrain's central 16 km
square, with 6 circular no-flight zones, and reports the child's peak RSS (``ru_maxrss``) and wall time.
The baseline (Python + imports + the default terrain, measured with 1 target) is printed too, so the
per-target cost is (peak − baseline) / N.

    python benchmarks/bench_validate.py [--sizes 500,1000,2000] [--timeout 300]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import sys
from colmas_app.cli import main
sys.exit(main(["validate", sys.argv[1]]))
"""


def scenario(n_targets: int, seed: int = 11) -> dict:
    import numpy as np

    from colmas_app.terrain import default_terrain

    t = default_terrain()
    rng = np.random.default_rng(seed)
    cx, cy = t.width_m / 2, t.height_m / 2
    zones = [(cx + dx, cy + dy) for dx, dy in ((-4000, -4000), (4000, 4000), (-4000, 4000), (4000, -4000),
                                                 (0, 6000), (0, -6000))]

    def free(x: float, y: float) -> bool:
        return all((x - zx) ** 2 + (y - zy) ** 2 > 700.0**2 for zx, zy in zones)

    def point(fid: str, kind: str, **props: object) -> dict:
        while True:
            x, y = cx + rng.uniform(-8000, 8000), cy + rng.uniform(-8000, 8000)
            if free(x, y):
                break
        lon, lat = t.to_lonlat(x, y)
        return {"type": "Feature", "id": fid, "geometry": {"type": "Point", "coordinates": [float(lon), float(lat)]},
                "properties": {"kind": kind, **props}}

    feats = [point(f"t-{i}", "target") for i in range(n_targets)]
    feats += [point(f"u-{i}", "uav", speed_mps=25) for i in range(5)]
    for k, (x, y) in enumerate(zones):
        lon, lat = t.to_lonlat(x, y)
        feats.append({"type": "Feature", "id": f"nfz-{k}", "geometry": {"type": "Point",
                      "coordinates": [float(lon), float(lat)]}, "properties": {"kind": "no_flight_zone", "radius_m": 400}})
    # visit radius 1 m: random targets may come closer than the default 50 m, which is refused as co-located
    return {"type": "FeatureCollection", "colmas": {"schema": 1, "simulation": {"visit_radius_m": 1.0}},
            "features": feats}


def measure(n: int, folder: Path, timeout_s: float) -> tuple[str, float, float]:
    path = folder / f"s{n}.geojson"
    path.write_text(json.dumps(scenario(n)))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-c", CHILD, str(path)]
    t0 = time.perf_counter()
    # a fresh process per size: ru_maxrss of RUSAGE_CHILDREN is the largest child so far, so wait4 each one
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _, status, usage = os.wait4(proc.pid, 0) if timeout_s <= 0 else _wait(proc, timeout_s)
    except TimeoutError:
        proc.kill()
        proc.wait()
        return "timeout", float("nan"), time.perf_counter() - t0
    wall = time.perf_counter() - t0
    err = proc.stderr.read() if proc.stderr else ""
    code = os.waitstatus_to_exitcode(status)
    outcome = "ok" if code == 0 else ("MemoryError" if "MemoryError" in err else f"exit {code}")
    if code == 2:
        outcome += ": " + err.strip().splitlines()[-1][:100]
    return outcome, usage.ru_maxrss / 1024.0, wall


def _wait(proc: subprocess.Popen, timeout_s: float) -> tuple[int, int, resource.struct_rusage]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            return pid, status, usage
        time.sleep(0.05)
    raise TimeoutError


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="500,1000,2000")
    ap.add_argument("--timeout", type=float, default=300.0)
    args = ap.parse_args()
    sizes = [1, *[int(s) for s in args.sizes.split(",")]]
    with tempfile.TemporaryDirectory() as tmp:
        base = None
        print(f"{'targets':>8} {'peak RSS MB':>12} {'above base MB':>14} {'KB/target':>10} {'wall s':>8}  outcome")
        for n in sizes:
            outcome, mb, wall = measure(n, Path(tmp), args.timeout)
            base = mb if base is None else base
            extra = mb - base
            per = extra * 1024 / n if n > 1 else float("nan")
            print(f"{n:>8} {mb:>12.0f} {extra:>14.0f} {per:>10.1f} {wall:>8.1f}  {outcome}", flush=True)


if __name__ == "__main__":
    main()
