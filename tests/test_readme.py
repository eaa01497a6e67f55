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


def _run_block(pattern: str, capsys) -> tuple[str, str]:
    """Run the README's Python block found by ``pattern`` from the project root; (its code, what it printed)."""
    block = re.search(pattern, README, re.S)
    assert block is not None
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(block.group(1), "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    return block.group(1), capsys.readouterr().out


def test_python_api_example_runs(capsys):
    _code, out = _run_block(r"## Python API\s+```python\n(.*?)```", capsys)
    assert "Visit(" in out


def test_pettingzoo_example_runs_the_learner_and_a_random_agent(capsys):
    code, out = _run_block(r"## Reinforcement learning \(PettingZoo\).*?```python\n(.*?)```", capsys)
    assert len(code.strip().splitlines()) <= 20
    got = dict(re.findall(r"^(learner|random): steady average idleness (\d+) s$", out, re.M))
    assert set(got) == {"learner", "random"}
    assert int(got["learner"]) < int(got["random"]), out  # learning beats choosing at random
