"""The average / worst trade-off benchmark: its Pareto front by hand, and one small case flown end to end."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.benchmark_modules import benchmark_module

plan_front = benchmark_module("plan_front")
Flown = plan_front.Flown


def test_the_front_keeps_what_nothing_beats_on_both_figures() -> None:
    """a (1, 5) and b (2, 3) trade; c (2, 6) is beaten by both; d equals a, and an equal is not a better one."""
    rows = [Flown("a", 1.0, 5.0), Flown("b", 2.0, 3.0), Flown("c", 2.0, 6.0), Flown("d", 1.0, 5.0)]
    assert plan_front.front(rows) == {"a", "b", "d"}


def test_a_map_case_flies_the_whole_family_and_reads_the_bounds_from_the_baselines() -> None:
    name, space, settings = plan_front._map_case("1r5x2")
    assert name == "patrolling_sim/1r5 ×2"
    lines = plan_front.run_case(name, space, settings, 0)
    rows = {}
    for line in lines:
        cells = [c.strip() for c in line.split("|")]
        if len(cells) == 6 and cells[3].replace(".", "").isdigit():
            rows[cells[2]] = (float(cells[3]), float(cells[4]))
    assert set(plan_front.STRATEGIES) <= set(rows)
    # one shared tour and a tour each were flown, and each objective's plans (a plan both give is flown once)
    for k in (1, 2):
        assert any(f"best of {k} group(s)" in label for label in rows), k
    for objective in ("average", "worst"):
        assert any(objective in label.partition("'s best")[0].split(" and ") for label in rows), objective
    assert len({label for label in rows if "group(s)" in label}) == sum("group(s)" in line for line in lines[4:])
    baselines = [v for k, v in rows.items() if k in plan_front.STRATEGIES and k != "qlearning"]
    bound = lines[2]
    assert f"average ≤ {min(a for a, _ in baselines):.3f} s" in bound
    assert f"worst ≤ {1.10 * min(w for _, w in baselines):.2f} s" in bound


def test_a_map_that_is_not_name_times_uavs_is_refused_with_an_example() -> None:
    with pytest.raises(SystemExit, match="NAME×UAVS"):
        plan_front._map_case("no_such_mapx4")
    with pytest.raises(SystemExit, match="e.g. 1r5x8"):
        plan_front._map_case("1r5")


def test_maps_never_seen_are_read_from_the_folder_given(tmp_path: Path) -> None:
    random_maps = benchmark_module("random_maps")
    random_maps.write_maps(tmp_path)
    name, space, _ = plan_front._map_case("rand_tree30x2", tmp_path)
    assert name == "patrolling_sim/rand_tree30 ×2" and len(space().uavs) == 2
    with pytest.raises(SystemExit, match=str(tmp_path)):
        plan_front._map_case("1r5x8", tmp_path)  # a shipped map is not in that folder
