"""The README's promises: its first lines are the two commands, and its Python example runs."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_first_lines_are_the_two_commands():
    lines = README.splitlines()
    assert lines[0] == "```bash"
    assert lines[1].startswith("pip install -e . && colmas serve")
    assert lines[2].startswith("bash scripts/test.sh")
    ci = (ROOT / ".ci" / "run").read_text()
    assert "bash scripts/test.sh" in ci


def test_python_api_example_runs(capsys):
    block = re.search(r"## Python API\s+```python\n(.*?)```", README, re.S)
    assert block is not None
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(block.group(1), "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out
    assert "Visit(" in out


def test_pettingzoo_example_runs_the_learner_and_a_random_agent(capsys):
    block = re.search(r"## Reinforcement learning \(PettingZoo\).*?```python\n(.*?)```", README, re.S)
    assert block is not None
    assert len(block.group(1).strip().splitlines()) <= 20
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(block.group(1), "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out
    got = dict(re.findall(r"^(learner|random): steady average idleness (\d+) s$", out, re.M))
    assert set(got) == {"learner", "random"}
    assert int(got["learner"]) < int(got["random"]), out  # learning beats choosing at random
