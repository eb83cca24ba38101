"""bench/planner_service.py: its PIGI mode compares the scorer's torch threads in one run,
and its flags are refused naming the flag before any stack comes up."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
MODEL = ROOT / "models" / "fridges.pt"
SCRIPT = ROOT / "bench" / "planner_service.py"


def _run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args],
        cwd=ROOT,
        timeout=timeout,
        capture_output=True,
        text=True,
    )


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["--planner", "pigi"], "--model"),
        (["--model", str(MODEL)], "--model"),
        (["--planner", "pigi", "--model", "nowhere.pt"], "--model"),
        (["--planner", "oracle"], "--planner"),
        (["--scorer-threads", "1"], "--scorer-threads"),
        (
            ["--planner", "pigi", "--model", str(MODEL), "--scorer-threads", "stack,0"],
            "--scorer-threads",
        ),
    ],
)
def test_a_bad_flag_is_refused_naming_it(args, flag, tmp_path):
    done = _run(*args, "--out", str(tmp_path / "out.json"))
    assert done.returncode == 2
    assert flag in done.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "out.json").exists()


@pytest.mark.slow
@pytest.mark.skipif(not MODEL.exists(), reason=f"no model at {MODEL}")
def test_pigi_jobs_compare_the_scorers_threads(tmp_path):
    out = tmp_path / "pigi.json"
    args = ["--planner", "pigi", "--model", str(MODEL), "--workers", "1"]
    args += ["--scorer-threads", "stack,2", "--seeds", "0:2", "--out", str(out)]
    done = _run(*args, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(out.read_text())
    assert result["planner"] == "pigi"
    assert [r["scorer_threads"] for r in result["runs"]] == ["stack", "2"]
    for run in result["runs"]:
        assert run["solved"] == 2 and run["scoring_seconds_mean"] > 0
    assert result["threads_2_over_stack_at_1_workers"] > 0
