"""Wall time of one benchmark: the local process pool vs a localhost Dask cluster.

Starts `dask scheduler` and N `dask worker --nthreads 1` processes, runs the same
`gnt-slam benchmark` once with `--workers N` and once with `--scheduler`, checks that the two
results.csv agree apart from wall-clock fields, and prints the times.

    python benchmarks/bench_cluster.py [--workers 2] [--max-steps 150] [--seeds 0-3] [--dask-first]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
WORLDS = "paper_corridor,office,generated:1"
STRATEGIES = "gnt,frontier"


def env() -> dict[str, str]:
    out = {k: v for k, v in os.environ.items() if k != "GNT_SLAM_ALL_CORES"}
    out["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), out.get("PYTHONPATH")) if p)
    return out


def spawn(args: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dask", *args], stdout=log.open("w"),
                            stderr=subprocess.STDOUT, env=env(), start_new_session=True)


def timed_benchmark(extra: list[str], out: Path, args) -> float:
    cmd = [sys.executable, "-m", "gnt_slam.cli", "benchmark", "--worlds", WORLDS,
           "--strategies", STRATEGIES, "--seeds", args.seeds, "--max-steps",
           str(args.max_steps), "--out", str(out), *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env(), stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def rows(out: Path) -> list[dict]:
    with (out / "results.csv").open() as f:
        return [{k: v for k, v in r.items() if not k.startswith(("wall_time_s", "timing_ms."))}
                for r in csv.DictReader(f)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--max-steps", type=int, default=150)
    parser.add_argument("--seeds", default="0-3")
    parser.add_argument("--dask-first", action="store_true", help="time the cluster first")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_cluster-"))
    sched_file = tmp / "scheduler.json"
    procs = [spawn(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                    "--scheduler-file", str(sched_file)], tmp / "scheduler.log")]
    try:
        while not sched_file.is_file():
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        procs += [spawn(["worker", address, "--nthreads", "1", "--no-dashboard",
                         "--local-directory", str(tmp / f"w{k}")], tmp / f"w{k}.log")
                  for k in range(args.workers)]
        time.sleep(5)  # workers register
        runs = {"local": ["--workers", str(args.workers)], "dask": ["--scheduler", address]}
        order = ["dask", "local"] if args.dask_first else ["local", "dask"]
        wall_s = {name: timed_benchmark(runs[name], tmp / name, args) for name in order}
        t_local, t_dask = wall_s["local"], wall_s["dask"]
    finally:
        for proc in procs:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait()
    n_runs = len(rows(tmp / "local"))
    same = rows(tmp / "local") == rows(tmp / "dask")
    print(f"| runner | workers | runs | wall time [s] |\n|---|---|---|---|\n"
          f"| local pool | {args.workers} | {n_runs} | {t_local:.1f} |\n"
          f"| Dask localhost cluster | {args.workers} | {n_runs} | {t_dask:.1f} |\n"
          f"results.csv equal apart from wall-clock fields: {same}  ({tmp})")


if __name__ == "__main__":
    main()
