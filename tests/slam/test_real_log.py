"""The real mit-csail log against its ground-truth relations (Kümmerle et al. 2009, CC-BY):
the relation-error floor of issue 11, and an injected false closure that must not break it.

Each run is a process of its own pinned to one core (tests/slam/real_log_runner.py), as the CLI
is, so the figures are the repeatable ones the README reports."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared/data"
LOG, RELATIONS = DATA / "mit-csail.clf", DATA / "mit-csail.relations"
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not (LOG.exists() and RELATIONS.exists()),
                                 reason=f"real log or relations not found under {DATA}")]
FLOOR_M = 0.10  # better than published scan matching on this log (0.106 m)


def _run(*extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "GNT_SLAM_ALL_CORES"}  # pinned
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    out = subprocess.run([sys.executable, str(ROOT / "tests/slam/real_log_runner.py"),
                          str(LOG), str(RELATIONS), *extra],
                         env=env, capture_output=True, text=True, check=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def clean():
    return _run()


def test_mit_csail_relation_error_floor(clean):
    assert clean["trans_mean_m"] <= FLOOR_M


def test_injected_false_closure_keeps_the_relation_error(clean):
    """A confident closure 2 m / 1 m / 1 rad off, between keyframes 40 apart, injected at
    keyframe 300 (before the first real loop): the back end must drop or discount it."""
    bad = _run("--inject", "300")
    assert bad["trans_mean_m"] <= 1.5 * clean["trans_mean_m"]
