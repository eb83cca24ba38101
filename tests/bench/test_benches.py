"""The reliability benches' quick modes run end to end (bench/fuzz.py, bench/chaos.py):
each brings a local stack up, does its work, meets its targets and takes the stack down."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
MODEL = ROOT / "models" / "fridges.pt"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not MODEL.exists(), reason=f"no model at {MODEL}"),
]


def _bench(script: str, out: Path, *args: str, timeout: float) -> dict:
    cmd = [sys.executable, str(ROOT / "bench" / script), "--out", str(out), *args]
    subprocess.run(cmd, check=True, cwd=ROOT, timeout=timeout, capture_output=True)
    return json.loads(out.read_text())


def test_fuzz_bench_quick(tmp_path):
    result = _bench("fuzz.py", tmp_path / "fuzz.json", "--cases", "150", timeout=600)
    assert set(result["services"]) == {"renderer", "scorer", "planner"}
    for name, service in result["services"].items():
        assert service["cases"] >= 150, name
        assert service["server_errors"] == 0 and service["contract_failures"] == 0, service
    assert result["met"]


def test_chaos_bench_quick(tmp_path):
    """About 90 s here: a few jobs with workers killed, Redis restarted, the scorer killed,
    a few clients polling."""
    result = _bench("chaos.py", tmp_path / "chaos.json", "--quick", timeout=900)
    kills = result["kills"]
    assert kills["lost"] == 0 and kills["stuck"] == 0 and kills["kills"] == 3, kills
    assert kills["with_retries"]["finished"] == kills["with_retries"]["jobs"]
    assert result["redis_restart"]["lost_in_restart"] == 0
    scorer = result["scorer_kill"]
    assert scorer["during"]["finished"] == scorer["during"]["jobs"], scorer
    assert scorer["later_used_scorer"] == scorer["later"]["jobs"], scorer
    load = result["load"]
    assert load["errors"] == 0
    # the API's own share of a status read, from its histogram: under what clients measure
    assert 0 < load["server_status_p50_ms"] <= load["server_status_p99_ms"]
