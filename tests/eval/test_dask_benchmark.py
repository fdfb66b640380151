"""`gnt-slam benchmark --scheduler`: a real `dask scheduler` and `dask worker` processes on
localhost, against the local pool; a worker killed mid-benchmark; the task's own pieces."""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from gnt_slam.cli import main as cli_main
from gnt_slam.eval.dask_runner import world_files
from gnt_slam.eval.dask_task import pack_folder, unpack_folder, write_world
from gnt_slam.world import load_world

REPO = Path(__file__).resolve().parents[2]
WALL_CLOCK = ("wall_time_s", "timing_ms.", "step_time_ms.", "real_time_factor", "peak_rss_mib")
# fields that measure the machine, not the run
START_TIMEOUT_S = 60.0
BROKEN_WORLD = "boundary: [[0, 0], [1, 0]]\n"  # loads on the worker, then fails: a failed run


def child_env() -> dict[str, str]:
    """The tests' environment for subprocesses, with the repeatable one-core pinning back on
    (conftest.py turns it off for in-process tests) and this tree first on the path."""
    env = {k: v for k, v in os.environ.items() if k != "GNT_SLAM_ALL_CORES"}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["MPLBACKEND"] = "Agg"
    return env


def start(args: list[str], log: Path) -> subprocess.Popen:
    with log.open("w") as f:  # a session of its own: kill the nanny and its worker together
        return subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=f,
                                stderr=subprocess.STDOUT, env=child_env(), cwd=log.parent,
                                start_new_session=True)


def stop(proc: subprocess.Popen, sig: int = signal.SIGTERM) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, sig)
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


@contextmanager
def local_cluster(folder: Path, n_workers: int = 2):
    """(scheduler address, {worker name: process}) of a scheduler and workers on localhost."""
    from distributed import Client

    folder.mkdir(parents=True, exist_ok=True)
    sched_file = folder / "scheduler.json"
    procs = [start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                    "--scheduler-file", str(sched_file)], folder / "scheduler.log")]
    workers = {}
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while not sched_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for k in range(n_workers):
            name = f"w{k}"
            workers[name] = start(["worker", address, "--name", name, "--nthreads", "1",
                                   "--no-dashboard", "--local-directory", str(folder / name)],
                                  folder / f"{name}.log")
            procs.append(workers[name])
        with Client(address, timeout=START_TIMEOUT_S, set_as_default=False) as client:
            client.wait_for_workers(n_workers, timeout=START_TIMEOUT_S)
        yield address, workers
    finally:
        for proc in reversed(procs):
            stop(proc)


def gnt_slam(*args: str, timeout_s: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gnt_slam.cli", *args], capture_output=True,
                          text=True, env=child_env(), timeout=timeout_s)


def read_rows(out: Path) -> list[dict]:
    with (out / "results.csv").open() as f:
        return list(csv.DictReader(f))


def without_wall_clock(row: dict) -> dict:
    return {k: v for k, v in row.items() if not k.startswith(WALL_CLOCK)}


def run_files(out: Path, name: str) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob(name))}


# --- a real cluster ----------------------------------------------------------------------------

@pytest.mark.slow
def test_cluster_benchmark_equals_local_pool_field_for_field(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text(BROKEN_WORLD)
    common = ["benchmark", "--worlds", f"paper_corridor,{broken}",
              "--strategies", "gnt,frontier", "--seeds", "0", "--max-steps", "40"]
    local = gnt_slam(*common, "--workers", "2", "--out", str(tmp_path / "local"))
    assert local.returncode == 0, local.stderr
    with local_cluster(tmp_path / "cluster") as (address, _):
        remote = gnt_slam(*common, "--scheduler", address, "--out", str(tmp_path / "dask"))
        assert remote.returncode == 0, remote.stderr
        again = gnt_slam(*common, "--scheduler", address, "--out", str(tmp_path / "dask"))
        assert again.returncode == 0, again.stderr

    rows_local, rows_dask = read_rows(tmp_path / "local"), read_rows(tmp_path / "dask")
    assert len(rows_dask) == 4 and list(rows_dask[0]) == list(rows_local[0])
    assert [without_wall_clock(r) for r in rows_dask] == [without_wall_clock(r)
                                                          for r in rows_local]
    failed = [r for r in rows_dask if r["terminated"] == "failed"]
    assert [r["world"] for r in failed] == ["broken", "broken"]
    assert all(r["error"].startswith(f"WorldError: {broken}: boundary") for r in failed)
    done = [r for r in rows_dask if r["terminated"] != "failed"]
    assert len(done) == 2 and all(int(r["steps"]) == 40 for r in done)
    # bit for bit: the SLAM estimate of every run, not only the rounded metrics
    for name in ("trajectory_est.tum", "pose_graph.g2o", "map.ply", "gnt_events.jsonl"):
        assert run_files(tmp_path / "dask", name) == run_files(tmp_path / "local", name)
        assert len(run_files(tmp_path / "dask", name)) == 2
    report = json.loads((tmp_path / "dask" / "benchmark.json").read_text())
    assert (report["runs"], report["skipped"], report["executed"]) == (4, 2, 2)  # the resume


@pytest.mark.slow
def test_killed_worker_every_run_finishes_exactly_once(tmp_path):
    from distributed import Client

    out = tmp_path / "bench"
    with local_cluster(tmp_path / "cluster") as (address, workers):
        bench = subprocess.Popen(
            [sys.executable, "-m", "gnt_slam.cli", "benchmark", "--worlds", "paper_corridor",
             "--strategies", "gnt,frontier", "--seeds", "0-2", "--max-steps", "60",
             "--scheduler", address, "--out", str(out)],
            env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        with Client(address, timeout=START_TIMEOUT_S, set_as_default=False) as client:
            in_flight = []
            deadline = time.monotonic() + START_TIMEOUT_S
            while not in_flight and time.monotonic() < deadline:
                processing = client.processing()
                names = {a: w["name"] for a, w in client.scheduler_info()["workers"].items()}
                in_flight = [k for a, keys in processing.items() if names.get(a) == "w0"
                             for k in keys]
                time.sleep(0.05)
            assert in_flight, "w0 never got a run"
            stop(workers["w0"], signal.SIGKILL)  # the machine dies mid-run
            finished_before_kill = len(list(out.glob("runs/*/*/*/*/metrics.json")))
        _, stderr = bench.communicate(timeout=600)
    assert bench.returncode == 0, stderr
    assert finished_before_kill < 6
    rows = read_rows(out)
    keys = [(r["label"], r["seed"]) for r in rows]
    assert sorted(keys) == sorted({(s, str(k)) for s in ("gnt", "frontier") for k in range(3)})
    assert all(r["terminated"] == "max_steps" and r["steps"] == "60" for r in rows), rows
    report = json.loads((out / "benchmark.json").read_text())
    assert (report["executed"], report["failed"]) == (6, 0)
    assert len(list(out.glob("runs/*/*/*/*/metrics.json"))) == 6
    assert not [p for p in out.rglob(".*") if ".tmp-" in p.name or ".old-" in p.name]


def test_unreachable_scheduler_is_a_one_line_error(tmp_path, capsys):
    with socket.socket() as s:  # a port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = cli_main(["benchmark", "--worlds", "paper_corridor", "--seeds", "0",
                     "--out", str(tmp_path / "b"), "--scheduler", f"tcp://127.0.0.1:{port}",
                     "--connect-timeout", "0.5"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith(f"gnt-slam: error: cannot reach the Dask scheduler at "
                          f"'tcp://127.0.0.1:{port}'") and "\n" not in err
    assert not list((tmp_path / "b").glob("runs/*"))


def test_workers_option_with_scheduler_is_refused(tmp_path, capsys):
    code = cli_main(["benchmark", "--worlds", "paper_corridor", "--out", str(tmp_path / "b"),
                     "--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"])
    assert code == 2 and "--workers is for the local pool" in capsys.readouterr().err


# --- the task's pieces -------------------------------------------------------------------------

def test_task_module_loads_no_numeric_library():
    """Unpickling a task on a worker must not load GTSAM/open3d before the task pins a core."""
    code = ("import pickle, sys\n"
            "from gnt_slam.eval.dask_runner import make_task\n"
            "from gnt_slam.eval.benchmark import RunSpec, run_config\n"
            "spec = RunSpec('paper_corridor', 'paper_corridor', 'gnt', 'slam', 0)\n"
            "print(pickle.dumps(make_task(spec, run_config(spec, None, 10))).hex())\n")
    blob = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=child_env(), check=True).stdout.strip()
    check = ("import pickle, sys\n"
             f"task = pickle.loads(bytes.fromhex('{blob}'))\n"
             "assert task.world.files[0][0] == 'paper_corridor.yaml', task.world\n"
             "print(sorted(m for m in ('gtsam', 'open3d', 'numpy', 'shapely') "
             "if m in sys.modules))\n")
    loaded = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True,
                            env=child_env(), check=True).stdout.strip()
    assert loaded == "[]"


def test_world_files_rebuild_raster_world_with_nested_image(tmp_path):
    source = REPO / "worlds"
    (tmp_path / "maps" / "img").mkdir(parents=True)
    (tmp_path / "maps" / "img" / "plan.pgm").write_bytes((source / "apartment.pgm").read_bytes())
    text = (source / "apartment.yaml").read_text().replace("apartment.pgm", "img/plan.pgm")
    assert "img/plan.pgm" in text
    (tmp_path / "maps" / "flat.yaml").write_text(text)
    for world in ("apartment", str(tmp_path / "maps" / "flat.yaml")):
        files = world_files(world)
        assert len(files.files) == 2  # the YAML and its image
        rebuilt = load_world(write_world(files, tmp_path / "worker" / Path(world).stem))
        original = load_world(world)
        assert rebuilt.name == original.name
        assert rebuilt.free_region.equals(original.free_region)


def test_generated_world_travels_by_name():
    files = world_files("generated:3")
    assert files.files == () and write_world(files, Path("/nonexistent")) == "generated:3"


def test_pack_unpack_folder_round_trip(tmp_path):
    src = tmp_path / "run"
    (src / "figures").mkdir(parents=True)
    (src / "metrics.json").write_text('{"steps": 3}')
    (src / "figures" / "final.png").write_bytes(bytes(range(256)) * 10)
    unpack_folder(pack_folder(src), tmp_path / "copy")
    assert {p.relative_to(tmp_path / "copy"): p.read_bytes()
            for p in (tmp_path / "copy").rglob("*") if p.is_file()} == {
        p.relative_to(src): p.read_bytes() for p in src.rglob("*") if p.is_file()}
