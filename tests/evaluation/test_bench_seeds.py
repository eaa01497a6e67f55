"""The per-seed benchmark: its set ratios are what its own per-seed figures give, and the noise run differs."""

from __future__ import annotations

import re

import pytest

from tests.benchmark_modules import benchmark_module

bench = benchmark_module("bench_seeds")


def test_the_set_ratios_are_the_per_seed_figures_means(capsys: pytest.CaptureFixture[str]) -> None:
    # a short run of the moving layout (4 of 12 targets driving): 2 sets of 2 seeds, partition against
    # partition_time, and partition again on other motion draws
    assert bench.main(["--seeds", "4", "--set-size", "2", "--horizon-s", "6000", "--strategies",
                       "partition,partition_time", "--noise", "partition"]) == 0
    out = capsys.readouterr().out
    worst: dict[str, dict[int, float]] = {}
    for name, seed, _avg, w in re.findall(r"^(\S+)\s+(\d)\s+([\d.]+)\s+([\d.]+)\s+(?:True|False)$", out, re.M):
        worst.setdefault(name, {})[int(seed)] = float(w)
    assert sorted(worst) == ["partition", "partition@+1000", "partition_time"]
    assert all(sorted(v) == [0, 1, 2, 3] for v in worst.values())
    assert worst["partition@+1000"] != worst["partition"]  # other motion draws, other gaps
    sets = re.findall(r"seeds (\d)-(\d): ([\d.]+) × partition_time;  noise ([\d.]+)", out)
    assert len(sets) == 2
    for first, last, ratio, noise in sets:
        group = range(int(first), int(last) + 1)
        mean = {name: sum(v[s] for s in group) / len(group) for name, v in worst.items()}
        assert float(ratio) == pytest.approx(mean["partition"] / mean["partition_time"], abs=6e-4)
        assert float(noise) == pytest.approx(mean["partition@+1000"] / mean["partition"], abs=6e-4)


def test_the_noise_strategy_must_be_run_itself() -> None:
    with pytest.raises(SystemExit):
        bench.main(["--strategies", "qlearning,partition", "--noise", "teams"])
