"""Fault-by-fault table (issue 14): GNT + SLAM on built-in worlds with each fault alone (at its
``harsh`` value) and with the presets, one seed; prints a markdown table.

Usage: .venv/bin/python benchmarks/bench_faults.py [--worlds office,loop,rooms]
       [--max-steps 600] [--seed 0] [--variants none,no-return,...]
"""

from __future__ import annotations

import argparse
import math
import time

from gnt_slam.determinism import pin_to_one_core

pin_to_one_core()  # before GTSAM and open3d load, so the run repeats bit for bit (as the CLI)

from gnt_slam.config import (  # noqa: E402
    FAULT_PRESETS,
    FaultPreset,
    FaultsConfig,
    GntSlamConfig,
    fault_preset,
)
from gnt_slam.explore.mission import Mission  # noqa: E402
from gnt_slam.explore.run import mission_metrics  # noqa: E402
from gnt_slam.world import load_world  # noqa: E402

HARSH = FAULT_PRESETS[FaultPreset.HARSH]
# one fault alone: (section, knobs) taken from the harsh preset
SINGLE_FAULTS = {
    "no-return": ("laser", ["no_return_prob"]),
    "short returns": ("laser", ["short_prob"]),
    "random returns": ("laser", ["random_prob"]),
    "beam dropout": ("laser", ["dropout_prob"]),
    "scan dropout": ("laser", ["scan_dropout_prob"]),
    "time offset": ("laser", ["time_offset_s"]),
    "wheel bias": ("odometry", ["wheel_radius_error", "wheel_radius_difference",
                                "track_width_error"]),
    "slip spikes": ("odometry", ["slip_prob"]),
    "collision slip": ("odometry", ["collision_slip_fraction"]),
    "false closures": ("events", ["false_closures"]),
    "kidnap": ("events", ["kidnap_at_step"]),
}
VARIANTS = ("none", *SINGLE_FAULTS, "realistic", "harsh")


def variant_faults(name: str) -> FaultsConfig:
    if name in ("none", "realistic", "harsh"):
        return fault_preset(name)
    section, knobs = SINGLE_FAULTS[name]
    values = {k: HARSH[section][k] for k in knobs}
    return FaultsConfig.model_validate({"preset": "custom", section: values})


def describe(name: str) -> str:
    if name not in SINGLE_FAULTS:
        return f"preset {name}"
    section, knobs = SINGLE_FAULTS[name]
    return ", ".join(f"{k}={HARSH[section][k]}" for k in knobs)


def run_one(world: str, name: str, seed: int, max_steps: int) -> dict:
    config = GntSlamConfig(seed=seed)
    config.sim.faults = variant_faults(name)
    config.explore.max_steps = max_steps
    world_obj = load_world(world)
    mission = Mission(world_obj, config)
    t0 = time.perf_counter()
    mission.run(max_steps)
    return mission_metrics(mission, world_obj, time.perf_counter() - t0)


def closures_cell(m: dict) -> str:
    fc = m["false_closures"]
    if not fc["injected"]:
        return ""
    return f"{fc['injected']} / {fc['rejected']} / {fc['down_weighted']} / {fc['effective']}"


def kidnap_cell(m: dict) -> str:
    k = m["kidnap"]
    if k is None:
        return ""
    if not k["relocalised"]:
        return f"lost ({k['error_final_m']:.2f} m)"
    where = f" at {k['relocalised_step']}" if k["relocalised_step"] is not None else ""
    return f"{k['relocalised_by']}{where}"


def row(world: str, name: str, m: dict) -> str:
    ate = m["ate_rmse_m"]
    ate_text = f"{ate:.3f}" if math.isfinite(ate) else "nan"
    return (f"| {world} | {name} | {ate_text} | {m['ate_rmse_odom_m']:.3f} | "
            f"{m['coverage']:.3f} | {m['terminated']} | {m['steps']} | {m['collisions']} | "
            f"{m['loop_closures']} | {closures_cell(m)} | {kidnap_cell(m)} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", default="office,loop,rooms")
    ap.add_argument("--max-steps", type=int, default=600)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variants", default=",".join(VARIANTS))
    args = ap.parse_args()
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    print(f"GNT + SLAM, seed {args.seed}, at most {args.max_steps} steps a run; a fault alone "
          "takes its value of the harsh preset:\n")
    for name in variants:
        print(f"- {name}: {describe(name)}")
    print("\n| world | faults | ATE SLAM [m] | ATE odometry [m] | coverage | terminated | steps "
          "| collisions | loop closures | false closures injected / rejected / down-weighted "
          "/ effective | kidnap |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    for world in [w.strip() for w in args.worlds.split(",") if w.strip()]:
        for name in variants:
            print(row(world, name, run_one(world, name, args.seed, args.max_steps)), flush=True)
    print(f"\n{time.perf_counter() - t0:.0f} s in all")


if __name__ == "__main__":
    main()
