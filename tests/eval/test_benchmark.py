"""Benchmark runner: parsing, aggregation on synthetic runs, and a small real benchmark."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gnt_slam.cli import main as cli_main
from gnt_slam.errors import ConfigError, WorldError
from gnt_slam.eval.benchmark import (
    RunOutcome,
    RunSpec,
    benchmark,
    parse_seeds,
    parse_worlds,
    plan_runs,
    read_finished,
    run_benchmark,
    run_config,
)
from gnt_slam.eval.summary import (
    csv_row,
    efficiency_ratio,
    errors_at_stamps,
    format_stat,
    position_errors,
    summary_markdown,
    write_figures,
)
from gnt_slam.io.tum import write_tum
from gnt_slam.world import load_world
from gnt_slam.world.generator import generate_world

E2E_MAX_STEPS = 80


# --- parsing -----------------------------------------------------------------------------------

def test_parse_seeds_ranges_and_lists():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("0,2,5") == [0, 2, 5]
    assert parse_seeds("3, 0-1,3") == [0, 1, 3]


@pytest.mark.parametrize("bad", ["", "a", "1-", "4-2", "-1", "0,,x", "1.5"])
def test_parse_seeds_rejects_bad_specs(bad):
    with pytest.raises(ConfigError, match="--seeds"):
        parse_seeds(bad)


def test_parse_worlds_expands_generated_and_checks_names():
    assert parse_worlds("paper_corridor,generated:2") == [
        ("paper_corridor", "paper_corridor"), ("generated:0", "generated_0"),
        ("generated:1", "generated_1")]
    with pytest.raises(WorldError, match="unknown world"):
        parse_worlds("no_such_world")
    with pytest.raises(ConfigError, match="generated:N"):
        parse_worlds("generated:0")
    with pytest.raises(ConfigError, match="twice"):
        parse_worlds("generated:1,generated:1")


def test_load_world_generated_is_the_seeded_generator():
    world = load_world("generated:3")
    expected = generate_world(3)
    assert world.name == "generated_3"
    assert world.free_region.equals(expected.free_region)
    np.testing.assert_array_equal(world.start, expected.start)
    with pytest.raises(WorldError, match="generated:K"):
        load_world("generated:x")


def test_plan_runs_labels_ablations_and_configs():
    specs = plan_runs("paper_corridor", "gnt,frontier", "slam,odometry", "0-1",
                      "no-map-primitives,round-covariance")
    labels = list(dict.fromkeys(s.label for s in specs))
    assert labels == ["gnt", "gnt[no-map-primitives]", "gnt[round-covariance]", "frontier"]
    assert len(specs) == 4 * 2 * 2
    spec = next(s for s in specs if s.ablation == "no-map-primitives")
    config = run_config(spec, None, max_steps=77)
    assert not config.gnt.map_aware_primitives and not config.explore.round_covariance
    assert config.explore.max_steps == 77 and config.seed == spec.seed
    spec = next(s for s in specs if s.ablation == "round-covariance")
    assert run_config(spec, None, None).explore.round_covariance
    with pytest.raises(ConfigError, match="--ablations"):
        plan_runs("paper_corridor", "gnt", "slam", "0", "no-such-ablation")
    tours = plan_runs("paper_corridor", "gnt", "slam", "0", "tour-latency,tour-both")
    objectives = {s.ablation: run_config(s, None, None).gnt.chase.tour_objective for s in tours}
    assert objectives == {None: "length", "tour-latency": "latency", "tour-both": "both"}
    rooms = plan_runs("paper_corridor", "gnt", "slam", "0", "room-first")
    assert {s.ablation: run_config(s, None, None).gnt.chase.room_first for s in rooms} == {
        None: False, "room-first": True}
    with pytest.raises(ConfigError, match="--mappings"):
        plan_runs("paper_corridor", "gnt", "lidar", "0", "")


def test_cli_bad_seed_spec_is_a_one_line_error(tmp_path, capsys):
    code = cli_main(["benchmark", "--worlds", "paper_corridor", "--seeds", "two",
                     "--out", str(tmp_path / "bench")])
    assert code == 2
    assert "--seeds" in capsys.readouterr().err
    assert not (tmp_path / "bench" / "runs").exists()


# --- aggregation on synthetic runs ------------------------------------------------------------

def fake_metrics(world: str, strategy: str, seed: int, to95: float | None) -> dict:
    return {"world": world, "strategy": strategy, "mapping": "slam", "seed": seed,
            "terminated": "complete", "steps": 100 + seed, "wall_time_s": 1.5,
            "path_length_m": 30.0, "coverage": 0.97,
            "coverage_curve": [[0.0, 0.1], [10.0, 0.6], [30.0, 0.97]],
            "path_length_to_90_m": 20.0, "path_length_to_95_m": to95,
            "ate_rmse_m": 0.05, "ate_rmse_odom_m": float("nan"),
            "gap_events": {"appear": 3, "merge": 1}, "timing_ms": {"sim": 0.5}}


def fake_outcome(tmp_path: Path, strategy: str, seed: int, to95: float | None) -> RunOutcome:
    spec = RunSpec("paper_corridor", "paper_corridor", strategy, "slam", seed)
    return RunOutcome(spec, spec.folder(tmp_path), fake_metrics("paper_corridor", strategy,
                                                                seed, to95))


def test_summary_efficiency_ratio_and_missing_values(tmp_path):
    outcomes = [fake_outcome(tmp_path, "gnt", 0, 20.0), fake_outcome(tmp_path, "frontier", 0, 40.0),
                fake_outcome(tmp_path, "gnt", 1, 30.0), fake_outcome(tmp_path, "frontier", 1, None)]
    failed = RunSpec("paper_corridor", "paper_corridor", "gnt", "slam", 2)
    outcomes.append(RunOutcome(failed, failed.folder(tmp_path), None, "RuntimeError: boom", True))
    rows = [csv_row(o) for o in outcomes]
    assert rows[0]["gap_events.merge"] == 1 and "coverage_curve" not in rows[0]
    assert rows[-1]["terminated"] == "failed" and "boom" in rows[-1]["error"]
    assert efficiency_ratio(rows[0], rows) == pytest.approx(0.5)
    assert efficiency_ratio(rows[2], rows) is None  # frontier never reached 95 %
    assert efficiency_ratio(rows[1], rows) is None  # the reference itself
    text = summary_markdown(rows)
    assert "## paper_corridor" in text and "## all worlds" in text
    gnt_line = next(line for line in text.splitlines() if line.startswith("| gnt | slam"))
    assert "0.50 [0.50–0.50] (1/3)" in gnt_line  # one pair of 3 gnt runs has both values
    assert "2 complete, 1 failed" in gnt_line
    assert format_stat([None, None], "{:.1f}") == "—"
    assert format_stat([1.0, 2.0, 3.0], "{:.1f}") == "2.0 [1.5–2.5]"


def test_position_errors_match_by_timestamp(tmp_path):
    t = np.arange(10) * 0.1
    gt = np.column_stack([t, np.zeros(10), np.zeros(10)])
    odom = gt + [0.0, 0.2, 0.0]
    kf = np.array([0, 4, 9])
    est = gt[kf] + [[0.0, 0.0, 0.0], [0.3, 0.4, 0.0], [0.0, 0.1, 0.0]]
    write_tum(tmp_path / "trajectory_gt.tum", t, gt)
    write_tum(tmp_path / "trajectory_odom.tum", t, odom)
    write_tum(tmp_path / "trajectory_est.tum", t[kf] + 0.01, est)  # stamps jitter < dt / 2
    errors = position_errors(tmp_path)
    np.testing.assert_allclose(errors.t_est_s, t[kf] + 0.01)
    np.testing.assert_allclose(errors.est_error_m, [0.0, 0.5, 0.1], atol=1e-6)
    np.testing.assert_allclose(errors.odom_error_m, np.full(10, 0.2), atol=1e-6)
    t_kept, _ = errors_at_stamps(np.array([5.0]), est[:1], t, gt)  # far from any gt stamp
    assert len(t_kept) == 0
    assert position_errors(tmp_path / "missing") is None


def test_write_figures_from_fake_runs(tmp_path):
    outcomes = [fake_outcome(tmp_path, s, k, 20.0) for s in ("gnt", "frontier") for k in (0, 1)]
    for outcome in outcomes:
        outcome.folder.mkdir(parents=True)
        t = np.arange(5) * 0.1
        poses = np.column_stack([t, t, t])
        for name in ("gt", "odom", "est"):
            write_tum(outcome.folder / f"trajectory_{name}.tum", t, poses + 0.01 * len(name))
    paths = write_figures(tmp_path / "figures", outcomes)
    assert [p.name for p in paths] == ["coverage_paper_corridor.png", "ate_paper_corridor.png"]
    assert all(p.stat().st_size > 1000 for p in paths)


def test_read_finished_reads_metrics_of_finished_runs_only(tmp_path):
    spec = RunSpec("paper_corridor", "paper_corridor", "gnt", "slam", 0)
    config = run_config(spec, None, 10)
    folder = spec.folder(tmp_path)
    assert read_finished(folder, config) is None
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text(json.dumps(fake_metrics("paper_corridor", "gnt", 0, 1.0)))
    assert read_finished(folder, config)["steps"] == 100


# --- a small real benchmark -------------------------------------------------------------------

def _metrics_mtimes(out: Path) -> dict[str, int]:
    """metrics.json of every finished run folder (not of hidden ones still being written)."""
    return {str(p.relative_to(out)): p.stat().st_mtime_ns
            for p in sorted(out.glob("runs/*/*/*/seed*/metrics.json"))}


@pytest.mark.slow
def test_two_worlds_two_strategies_benchmark_and_resume(tmp_path):
    out = tmp_path / "bench"
    summary = run_benchmark(worlds="paper_corridor,generated:1", strategies="gnt,frontier",
                            mappings="slam", seeds="0", ablations="", config_path=None,
                            out_dir=out, workers=2, max_steps=E2E_MAX_STEPS, progress=False)
    assert summary == out / "summary.md"
    with (out / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4
    assert {(r["world"], r["label"]) for r in rows} == {
        (w, s) for w in ("paper_corridor", "generated_0") for s in ("gnt", "frontier")}
    assert all(r["terminated"] in ("complete", "max_steps", "stuck") for r in rows), rows
    assert all(0.0 < float(r["coverage"]) <= 1.0 and int(r["steps"]) <= E2E_MAX_STEPS
               for r in rows)
    assert all(math.isfinite(float(r["ate_rmse_m"])) for r in rows)
    text = summary.read_text()
    for heading in ("## paper_corridor", "## generated_0", "## all worlds"):
        assert heading in text
    assert text.count("| gnt | slam |") == 3 and text.count("| frontier | slam |") == 3
    for world in ("paper_corridor", "generated_0"):
        for kind in ("coverage", "ate"):
            assert (out / "figures" / f"{kind}_{world}.png").stat().st_size > 1000
    assert json.loads((out / "benchmark.json").read_text())["executed"] == 4
    first = _metrics_mtimes(out)
    assert len(first) == 4

    again = benchmark(worlds="paper_corridor,generated:1", strategies="gnt,frontier",
                      mappings="slam", seeds="0", out_dir=out, workers=2,
                      max_steps=E2E_MAX_STEPS)
    assert again.count(executed=True) == 0 and again.count(executed=False) == 4
    assert json.loads((out / "benchmark.json").read_text())["skipped"] == 4
    assert _metrics_mtimes(out) == first
    with (out / "results.csv").open() as f:
        assert list(csv.DictReader(f)) == rows


@pytest.mark.slow
def test_benchmark_killed_mid_way_resumes_only_unfinished_runs(tmp_path):
    """kill -9 of the benchmark and its pool: finished runs stay, nothing half-written looks
    finished, and the next invocation computes exactly the runs that were missing."""
    out = tmp_path / "bench"
    args = dict(worlds="paper_corridor", strategies="gnt,frontier", mappings="slam",
                seeds="0-2", max_steps=60)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (str(Path(__file__).resolve().parents[2]), os.environ.get("PYTHONPATH")) if p))
    proc = subprocess.Popen(
        [sys.executable, "-m", "gnt_slam.cli", "benchmark", "--worlds", args["worlds"],
         "--strategies", args["strategies"], "--seeds", args["seeds"], "--max-steps",
         str(args["max_steps"]), "--workers", "1", "--out", str(out)],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 300
    while not ((out / "runs").exists() and _metrics_mtimes(out)):
        assert proc.poll() is None and time.monotonic() < deadline, "no run finished"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = _metrics_mtimes(out)
    assert 1 <= len(before) < 6
    assert not (out / "results.csv").exists()
    visible = [p for p in (out / "runs").glob("*/*/*/*") if not p.name.startswith(".")]
    assert sorted(str(p.relative_to(out) / "metrics.json") for p in visible) == sorted(before)

    result = benchmark(out_dir=out, workers=2, **args)
    assert result.count(executed=False) == len(before)
    assert result.count(executed=True) == 6 - len(before)
    assert result.count(failed=True) == 0
    after = _metrics_mtimes(out)
    assert len(after) == 6 and {k: after[k] for k in before} == before  # untouched
    with (out / "results.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 6
