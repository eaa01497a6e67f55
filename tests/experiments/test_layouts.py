"""The benchmarks' generated layouts are scenarios the project accepts (they were refused: targets 27 m apart)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from colmas_app.world.load import build_world

_SPEC = importlib.util.spec_from_file_location("layouts", Path(__file__).parents[2] / "benchmarks" / "layouts.py")
assert _SPEC is not None and _SPEC.loader is not None
layouts = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(layouts)


@pytest.mark.parametrize("kind", layouts.LAYOUTS)
def test_every_generated_layout_passes_the_scenario_check(kind: str) -> None:
    for seed in range(3):
        scenario = layouts.layout(kind, seed)
        world = build_world(scenario)  # checks everything: raises on any problem
        xy = np.array([world.target_xy[t.id] for t in scenario.targets])
        gaps = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
        np.fill_diagonal(gaps, np.inf)
        assert gaps.min() >= layouts.MIN_GAP_M - 1.0  # metres on the terrain's local frame
        assert scenario == layouts.layout(kind, seed)  # the same seed gives the same layout
