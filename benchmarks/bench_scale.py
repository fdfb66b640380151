"""Per-step time and peak memory against world size (issue 13): a table and a log-log plot.

Every run is a fresh ``gnt-slam explore`` process (pinned to one core, as every run is), so its
``peak_rss_mib`` is its own; the numbers are read from the run's metrics.json. Worlds: two
built-ins, the real floor plans of ``../shared/data/floorplans`` (when present) and a
100 x 100 m generated campus of 400 rooms.

    python benchmarks/bench_scale.py [--steps 400] [--strategies gnt,frontier] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
FLOORPLANS = ROOT.parent / "shared" / "data" / "floorplans"
CAMPUS = {"seed": 0, "n_rooms": 400, "loops": 60, "min_room_m": 4.0, "max_room_m": 6.0}


def campus_world(folder: Path) -> Path:
    """The generated 100 x 100 m campus as a polygon-world YAML file."""
    from gnt_slam.world.generator import generate_world

    world = generate_world(**CAMPUS)
    path = folder / "campus.yaml"
    import shapely

    rings = [shapely.get_coordinates(world.free_region.exterior).tolist()]
    holes = [shapely.get_coordinates(h).tolist() for h in world.free_region.interiors]
    doc = {"name": "campus_100m", "boundary": rings[0], "obstacles": holes,
           "start": world.start.tolist(), "description": "generated campus, 400 rooms"}
    path.write_text(yaml.safe_dump(doc))
    return path


def worlds(folder: Path) -> list[str]:
    names = ["rooms", "office"]
    names += sorted(str(p) for p in FLOORPLANS.glob("*.yaml"))
    names.append(str(campus_world(folder)))
    return names


def run(world: str, strategy: str, steps: int, folder: Path) -> dict:
    out = folder / f"{Path(world).stem}_{strategy}"
    cmd = [sys.executable, "-m", "gnt_slam.cli", "explore", "--world", world, "--strategy",
           strategy, "--max-steps", str(steps), "--out", str(out)]
    subprocess.run(cmd, check=True, capture_output=True)
    return json.loads((out / "metrics.json").read_text())


def world_area_m2(world: str) -> float:
    from gnt_slam.world import load_world

    w, h = load_world(world).size_m
    return w * h


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--strategies", default="gnt,frontier")
    ap.add_argument("--out", type=Path, default=None, help="keep the run folders here")
    args = ap.parse_args()
    folder = args.out or Path(tempfile.mkdtemp(prefix="bench_scale_"))
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    print(f"{'world':18s} {'area m2':>9s} {'strategy':9s} {'mean ms':>8s} {'p95 ms':>7s} "
          f"{'RTF':>6s} {'RSS MiB':>8s}")
    for world in worlds(folder):
        area = world_area_m2(world)
        for strategy in args.strategies.split(","):
            m = run(world, strategy, args.steps, folder)
            step = m["step_time_ms"]
            rows.append({"world": m["world"], "area_m2": area, "strategy": strategy, **step,
                         "rtf": m["real_time_factor"], "rss_mib": m["peak_rss_mib"]})
            print(f"{m['world']:18s} {area:9.0f} {strategy:9s} {step['mean']:8.2f} "
                  f"{step['p95']:7.2f} {m['real_time_factor']:6.1f} {m['peak_rss_mib']:8.0f}",
                  flush=True)
    (folder / "bench_scale.json").write_text(json.dumps(rows, indent=1))
    plot(rows, folder / "bench_scale.png")
    print(f"table: {folder / 'bench_scale.json'}  plot: {folder / 'bench_scale.png'}")


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for strategy, marker in (("gnt", "o"), ("frontier", "s")):
        sel = [r for r in rows if r["strategy"] == strategy]
        if not sel:
            continue
        area = [r["area_m2"] for r in sel]
        axes[0].loglog(area, [r["mean"] for r in sel], marker, label=f"{strategy} mean")
        axes[0].loglog(area, [r["p95"] for r in sel], marker, mfc="none", label=f"{strategy} p95")
        axes[1].loglog(area, [r["rss_mib"] for r in sel], marker, label=strategy)
    axes[0].axhline(10.0, color="grey", ls="--", lw=0.8, label="10 ms (20x real time)")
    axes[0].set(xlabel="world bounding area [m²]", ylabel="time per step [ms]")
    axes[1].axhline(2048.0, color="grey", ls="--", lw=0.8, label="2 GiB")
    axes[1].set(xlabel="world bounding area [m²]", ylabel="peak RSS [MiB]")
    for ax in axes:
        ax.legend(fontsize=7)
        ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
