"""`colmas run --until-converged` with `--sim-time` as its cap: exit 3 when the cap is reached unconverged."""

from __future__ import annotations

import json

from colmas_app.cli import main
from tests.cli.test_compare import ring_graph


def test_until_converged_capped_by_sim_time(tmp_path, capsys):
    g = ring_graph(tmp_path / "ring.xml")
    out = tmp_path / "sol.geojson"
    # a ring of 6 × 10 flown by the teams plan: its pattern settles within a few hundred decisions
    code = main(["run", str(g), "--uavs", "2", "--strategy", "teams", "--until-converged", "--sim-time", "50000",
                 "-o", str(out), "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["converged"] and report["sim_time_s"] < 50_000
    assert report["converged_by_uav"] == {"u-1": True, "u-2": True}
    # the same with a cap too short to prove a pattern: exit 3, the solution still written
    out.unlink()
    assert main(["run", str(g), "--uavs", "2", "--strategy", "teams", "--until-converged", "--sim-time", "50",
                 "-o", str(out)]) == 3
    captured = capsys.readouterr()
    assert "not converged" in captured.err and "0 of 2 UAVs stable" in captured.out and out.exists()
