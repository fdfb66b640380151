"""Faults in the closed loop (issue 14): `none` is the clean run bit for bit, `harsh` does not
crash, injected closures and a kidnap are counted, and the kidnap verdict has known answers."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gnt_slam.cli import main
from gnt_slam.config import GntSlamConfig, fault_preset
from gnt_slam.eval.faults import kidnap_response
from gnt_slam.explore.mission import Mission
from gnt_slam.explore.recorder import StepRecord
from gnt_slam.explore.run import mission_metrics
from gnt_slam.sim.simulator import KidnapEvent
from gnt_slam.world import load_world

WALL_CLOCK_KEYS = {"wall_time_s", "timing_ms", "step_time_ms", "real_time_factor",
                   "peak_rss_mib"}


def run(config: GntSlamConfig, world: str, steps: int) -> tuple[Mission, dict]:
    world_obj = load_world(world)
    mission = Mission(world_obj, config)
    mission.run(steps)
    metrics = mission_metrics(mission, world_obj, 1.0)
    return mission, {k: v for k, v in metrics.items() if k not in WALL_CLOCK_KEYS}


def _pinned_cli_run(out: Path, *extra: str) -> dict:
    """One `gnt-slam explore` subprocess, pinned to one core (gnt_slam/determinism.py): only a
    pinned process repeats to the last bit (the test process keeps every core)."""
    env = {k: v for k, v in os.environ.items() if k != "GNT_SLAM_ALL_CORES"}
    cmd = [sys.executable, "-m", "gnt_slam.cli", "explore", "--world", "rooms", "--seed", "3",
           "--max-steps", "80", "--out", str(out), *extra]
    subprocess.run(cmd, check=True, env=env, capture_output=True)
    metrics = json.loads((out / "metrics.json").read_text())
    return {k: v for k, v in metrics.items() if k not in WALL_CLOCK_KEYS | {"faults"}}


def test_faults_none_is_the_default_run_bit_for_bit(tmp_path):
    a = _pinned_cli_run(tmp_path / "default")
    b = _pinned_cli_run(tmp_path / "none", "--faults", "none")
    assert a == b
    for f in ("trajectory_gt.tum", "trajectory_odom.tum", "trajectory_est.tum"):
        assert (tmp_path / "default" / f).read_bytes() == (tmp_path / "none" / f).read_bytes()
    # and a fault does change the run (the comparison above can fail)
    slipping = GntSlamConfig(seed=3)
    slipping.sim.faults.odometry.wheel_radius_error = 0.02
    _, c = run(slipping, "rooms", 80)
    assert c["ate_rmse_odom_m"] != a["ate_rmse_odom_m"]


def test_harsh_preset_on_office_keeps_running_and_counts_its_faults():
    config = GntSlamConfig(seed=0)
    config.sim.faults = fault_preset("harsh")
    ev = config.sim.faults.events
    ev.kidnap_at_step, ev.false_closures = 120, 1
    # a keyframe the first 200 steps reach (26 keyframes at 44eebef), 15 after the one it
    # joins
    ev.false_closure_first_keyframe, ev.false_closure_span_keyframes = 20, 1
    ev.false_closure_min_separation = 15
    mission, metrics = run(config, "office", 200)
    assert metrics["steps"] == 200 and metrics["faults"] == "harsh"
    assert math.isfinite(metrics["ate_rmse_m"]) and metrics["ate_rmse_m"] < 2.0
    counts = metrics["fault_counts"]
    assert counts["scans_lost"] > 0 and counts["scans_skipped"] == counts["scans_lost"]
    fc = metrics["false_closures"]
    assert fc["injected"] == 1 == fc["rejected"] + fc["down_weighted"] + fc["effective"]
    assert mission.mapper.stats.loop_closures_injected == 1
    assert metrics["loop_closures"] == mission.mapper.stats.loop_closures_accepted
    kidnap = metrics["kidnap"]
    assert kidnap["step"] == 120 and kidnap["offset_m"] == pytest.approx(1.0, abs=1e-6)
    assert kidnap["error_after_m"] > 0.5  # the estimate did not see it coming


def _records(errors_m: list[float]) -> list[StepRecord]:
    """Steps 0.. with the estimate errors_m east of the truth."""
    return [StepRecord(k, 0.2 * k, np.array([k * 0.1, 0.0, 0.0]),
                       np.zeros(3), np.array([k * 0.1 + e, 0.0, 0.0]), 0.0, 0.0)
            for k, e in enumerate(errors_m)]


@pytest.mark.parametrize("errors, closures, expected", [
    ([0.1, 0.1, 0.2, 0.3, 0.2], [], (True, None, "never lost")),
    ([0.1, 0.1, 1.0, 0.9, 0.3, 0.2], [4], (True, 4, "loop closure")),
    ([0.1, 0.1, 1.0, 0.6, 0.4, 0.2], [], (True, 4, "scan matching")),
    ([0.1, 0.1, 1.0, 1.1, 0.9], [3], (False, None, None)),
])
def test_kidnap_verdicts(errors, closures, expected):
    event = KidnapEvent(2, np.array([0.2, 0.0, 0.0]), np.array([1.2, 0.0, 0.0]))
    out = kidnap_response(event, _records(errors), closures, 0.5)
    assert (out["relocalised"], out["relocalised_step"], out["relocalised_by"]) == expected
    assert out["offset_m"] == 1.0 and out["error_after_m"] == errors[2]


def test_unknown_preset_is_one_line_exit_2(tmp_path, capsys):
    code = main(["explore", "--world", "rooms", "--faults", "nasty", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nasty" in err and "realistic" in err
