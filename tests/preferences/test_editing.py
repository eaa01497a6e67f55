"""Editing drawn patrols: taking patterns, moving a target in its cycle and between UAVs (hand-checked)."""

from __future__ import annotations

import pytest

from colmas_app.preferences.editing import EditError, owner, reassign, shift, take_patterns

# a 3 × 2 grid, 1 km apart: a b c on y = 0, d e f on y = 1000
XY = {"a": (0.0, 0.0), "b": (1000.0, 0.0), "c": (2000.0, 0.0),
      "d": (0.0, 1000.0), "e": (1000.0, 1000.0), "f": (2000.0, 1000.0)}


def test_take_patterns_inserts_the_missed_targets_where_they_add_least() -> None:
    walks, inserted = take_patterns({"u-1": ("a", "b", "e", "d"), "u-2": ("c", "f", "x")}, XY)
    # f → c → f is a bounce; "x" is not a target of the scenario and is dropped
    assert walks == {"u-1": ["a", "b", "e", "d"], "u-2": ["c", "f"]}
    assert inserted == []
    walks, inserted = take_patterns({"u-1": ("a", "b", "e", "d"), "u-2": ("c", "f")}, {**XY, "g": (3000.0, 0.0)})
    # g next to c (c → g → f adds 1000 + 1414 − 1000; any place on u-1 adds more)
    assert walks["u-2"] == ["c", "g", "f"] and inserted == ["g"]
    with pytest.raises(EditError, match="no patterns to take yet"):
        take_patterns({"u-1": ("zz",)}, XY)


def test_shift_moves_one_stop_around_the_closed_cycle() -> None:
    walks = {"u-1": ["a", "b", "c"], "u-2": ["d", "e", "f"]}
    assert shift(walks, "b", -1) == {"u-1": ["b", "a", "c"], "u-2": ["d", "e", "f"]}
    assert shift(walks, "b", 1) == {"u-1": ["a", "c", "b"], "u-2": ["d", "e", "f"]}
    assert shift(walks, "a", -1)["u-1"] == ["c", "b", "a"]  # the first stop earlier: it becomes the last
    assert shift(walks, "f", 1)["u-2"] == ["f", "e", "d"]
    assert shift(walks, "a", 2)["u-1"] == ["b", "c", "a"]
    assert walks == {"u-1": ["a", "b", "c"], "u-2": ["d", "e", "f"]}  # never changed in place
    with pytest.raises(EditError, match="only one order"):
        shift({"u-1": ["a", "b"]}, "a", 1)
    with pytest.raises(EditError, match="zz is in no drawn patrol"):
        shift(walks, "zz", 1)


def test_reassign_moves_a_target_to_the_cheapest_place_of_another_walk() -> None:
    walks = {"u-1": ["a", "b", "c", "f"], "u-2": ["d", "e"]}
    out = reassign(walks, "b", "u-2", XY)
    # into d → e → d: after d (d → b → e: 1414 + 1000 − 1000) ties with after e; the first wins
    assert out == {"u-1": ["a", "c", "f"], "u-2": ["d", "b", "e"]}
    assert owner(out, "b") == "u-2"
    out = reassign(out, "a", "u-2", XY)  # d → a → b: adds 1000 + 1000 − 1414, the least
    assert out["u-2"] == ["d", "a", "b", "e"] and out["u-1"] == ["c", "f"]
    with pytest.raises(EditError, match="u-1 would keep fewer than two targets"):
        reassign(out, "c", "u-2", XY)
    with pytest.raises(EditError, match="already belongs to u-2"):
        reassign(out, "a", "u-2", XY)
    assert reassign({"u-1": ["a", "b", "c"]}, "c", "u-3", XY) == {"u-1": ["a", "b"], "u-3": ["c"]}
