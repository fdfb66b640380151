"""`gnt-slam explore`: load, run a mission, write the run folder (DESIGN.md "Run folder")."""

from __future__ import annotations

import logging
import math
import resource
import time
from pathlib import Path

import numpy as np
from pydantic import ValidationError
from tqdm import tqdm

from gnt_slam.config import (
    ExploreConfig,
    GntSlamConfig,
    dump_config,
    fault_preset,
    format_validation,
    load_config,
)
from gnt_slam.errors import ConfigError
from gnt_slam.eval.faults import fault_metrics
from gnt_slam.eval.trajectory import ate_rmse
from gnt_slam.explore.mission import Mission
from gnt_slam.explore.recorder import MissionRecorder
from gnt_slam.io.g2o import write_g2o
from gnt_slam.io.map_server import write_map_server
from gnt_slam.io.ply import write_ply
from gnt_slam.io.run_folder import atomic_folder, write_json, write_jsonl
from gnt_slam.io.tum import write_tum
from gnt_slam.viz.live import live_closed, make_live_view
from gnt_slam.world import World, load_world

log = logging.getLogger(__name__)

GIF_EVERY_STEPS = 10  # snapshot spacing with --gif
STORY_EVERY_STEPS = 25  # snapshot spacing otherwise (for the four moments of final.png)


def resolve_config(
    config_path: Path | None, strategy: str | None = None, mapping: str | None = None,
    seed: int | None = None, max_steps: int | None = None, return_home: bool | None = None,
    max_path_m: float | None = None, faults: str | None = None,
) -> GntSlamConfig:
    """The config file (or defaults) with the command-line choices that were given applied
    and validated; a saved ``config.yaml`` re-run with ``--config`` reproduces its run.
    ``faults`` names a preset (config.FAULT_PRESETS) that replaces the ``sim.faults`` section."""
    config = load_config(config_path)
    overrides = [
        (config, "seed", seed), (config.explore, "strategy", strategy),
        (config.explore, "mapping", mapping), (config.explore, "max_steps", max_steps),
        (config.explore, "return_home", return_home), (config.explore, "max_path_m", max_path_m),
    ]
    try:
        if faults is not None:
            config.sim.faults = fault_preset(faults)
        for section, field, value in overrides:
            if value is not None:
                setattr(section, field, value)
    except ValidationError as err:
        raise ConfigError(f"command line: {format_validation(err)}", config_path) from None
    return config


def keyframe_ate(mission: Mission) -> tuple[float, float]:
    """ATE RMSE [m] of the final keyframe estimates and of odometry at the same instants."""
    steps = mission.recorder.steps
    if not mission.mapper.keyframes or not steps:
        return float("nan"), float("nan")
    t_steps = np.array([r.t_s for r in steps])
    stamps = np.array([kf.stamp_s for kf in mission.mapper.keyframes])
    idx = np.clip(np.searchsorted(t_steps, stamps - 1e-9), 0, len(steps) - 1)
    true = np.array([steps[i].T_world_robot for i in idx])
    est = np.array([kf.T_map_robot for kf in mission.mapper.keyframes])
    odom = np.array([steps[i].T_odom_robot for i in idx])
    return ate_rmse(est, true), ate_rmse(odom, true)


def finish_overhead(path_length_m: float, to_95_m: float | None) -> float | None:
    """Whole path / path to 95 % coverage: how long the robot kept driving once the space
    was seen (None if 95 % was never reached)."""
    return round(path_length_m / to_95_m, 3) if to_95_m else None


def peak_rss_mib() -> float:
    """Peak resident set size of this process [MiB] (Linux reports ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def mission_metrics(mission: Mission, world: World, wall_time_s: float) -> dict:
    cfg = mission.config
    ate, ate_odom = keyframe_ate(mission)
    tree = getattr(mission.strategy, "tree", None)
    timing = mission.timing_summary_ms()
    to_95 = mission.path_length_to(0.95)
    exploration_m = (mission.exploration_path_m if mission.exploration_path_m is not None
                     else mission.sim.path_length_m)
    return {
        "world": world.name,
        "strategy": cfg.explore.strategy,
        "mapping": cfg.explore.mapping,
        "seed": cfg.seed,
        "terminated": mission.state.terminated,
        "steps": mission.state.step,
        "sim_time_s": round(mission.sim_time_s, 3),
        "wall_time_s": round(wall_time_s, 3),
        "path_length_m": round(mission.sim.path_length_m, 3),
        "coverage": round(mission.coverage.coverage, 5),
        "coverage_curve": mission.coverage_curve(),
        "path_length_to_90_m": mission.path_length_to(0.90),
        "path_length_to_95_m": to_95,
        "collisions": mission.sim.collisions,
        "ate_rmse_m": round(ate, 4),
        "ate_rmse_odom_m": round(ate_odom, 4),
        "loop_closures": mission.mapper.stats.loop_closures_accepted,
        "keyframes": len(mission.mapper.keyframes),
        "gnt_nodes": (tree.graph.number_of_nodes() - 1) if tree is not None else 0,
        "gnt_repairs": tree.repairs if tree is not None else 0,
        "frontier_fallback_steps": getattr(mission.strategy, "frontier_fallback_steps", 0),
        "gnt_unresolved_leaves": getattr(mission.strategy, "unresolved_leaves", 0),
        "leaves_closed_by": dict(getattr(mission.strategy, "leaves_closed_by", {})),
        # reachable frontiers left that the navigator gave up on ("stuck" when > 0 at the
        # end), frontiers the robot's body reaches but the planner's margin cuts off, and
        # (GNT) frontiers closed by the map at the last search: they hide no open space
        "frontiers_given_up": getattr(getattr(mission.strategy, "search", None), "given_up", 0),
        "frontiers_cut_off": getattr(getattr(mission.strategy, "search", None), "cut_off", 0),
        "frontiers_hiding_nothing": getattr(getattr(mission.strategy, "search", None),
                                            "hiding_nothing", 0),
        # the navigator: paths planned, stops (bumper contacts and contacts the live scan saw
        # coming, each a back-up and a replan) and goals given up (blacklisted after a failure)
        "navigation": {"replans": mission.nav.replans, "stops": mission.nav.bumps,
                       "goals_given_up": mission.nav.goals_given_up},
        "finish_overhead": finish_overhead(exploration_m, to_95),
        "return_home_path_m": round(mission.return_home_path_m, 3),
        "returned_home": mission.returned_home,
        "gap_events": {
            k: mission.state.gap_events.get(k, 0) for k in ("appear", "disappear", "split", "merge")
        },
        "timing_ms": timing,
        "step_time_ms": timing["step"],
        "real_time_factor": round(mission.sim_time_s / wall_time_s, 2) if wall_time_s > 0 else None,
        "peak_rss_mib": round(peak_rss_mib(), 1),
        **fault_metrics(mission),
    }


def write_run_folder(folder: Path, mission: Mission, metrics: dict, gif: bool) -> None:
    """Every file of DESIGN.md's run folder, into ``folder``."""
    from gnt_slam.viz.animation import write_gif
    from gnt_slam.viz.figures import save_coverage_figure, save_final_figure

    rec, mapper = mission.recorder, mission.mapper
    (folder / "figures").mkdir()
    (folder / "config.yaml").write_text(dump_config(mission.config))
    write_json(folder / "metrics.json", metrics)
    t_s = np.array([r.t_s for r in rec.steps])
    write_tum(folder / "trajectory_gt.tum", t_s, rec.array("T_world_robot"))
    write_tum(folder / "trajectory_odom.tum", t_s, rec.array("T_odom_robot"))
    kf_t = np.array([kf.stamp_s for kf in mapper.keyframes])
    kf_T = np.array([kf.T_map_robot for kf in mapper.keyframes]).reshape(-1, 3)
    write_tum(folder / "trajectory_est.tum", kf_t, kf_T)
    write_g2o(folder / "pose_graph.g2o", mapper.keyframes, mapper.edges)
    write_ply(folder / "map.ply", mapper.point_map.points_xy)
    if mission.grid is not None:
        occ, res, origin = mission.grid.to_map_server()
        write_map_server(folder / "map", occ, res, origin)
    tree = getattr(mission.strategy, "tree", None)
    write_jsonl(folder / "gnt_events.jsonl", tree.event_log if tree is not None else [])
    write_json(folder / "gnt_final.json", tree.to_node_link() if tree is not None else {})
    save_final_figure(folder / "figures" / "final.png", mission)
    save_coverage_figure(folder / "figures" / "coverage.png", [metrics])
    if gif:
        write_gif(folder / "exploration.gif", mission)


def step_cap(explore: ExploreConfig, free_area_m2: float) -> int:
    """The step cap of a run: ``max_steps`` if set, else max(min_steps, steps_per_m2 x the
    world's free area). The harness sets it from the world (the robot never reads it): a
    safety net that scales with the building, never the way a run is meant to end."""
    if explore.max_steps is not None:
        return explore.max_steps
    return max(explore.min_steps, math.ceil(explore.steps_per_m2 * free_area_m2))


def run_explore(
    world: str,
    strategy: str = "gnt",
    mapping: str = "slam",
    seed: int = 0,
    config_path: Path | None = None,
    out_dir: Path = Path("runs/explore"),
    max_steps: int | None = None,
    gif: bool = False,
    progress: bool = False,
    config: GntSlamConfig | None = None,
    return_home: bool | None = None,
    max_path_m: float | None = None,
    rrd_path: Path | None = None,
    viewer: bool = False,
    faults: str | None = None,
) -> dict:
    """Explore ``world`` and write the run folder ``out_dir``; returns metrics.json's content.
    ``rrd_path`` / ``viewer``: also record the run with rerun (gnt_slam/viz/rerun_log.py)."""
    if config is None:
        config = resolve_config(config_path, strategy, mapping, seed, max_steps, return_home,
                                max_path_m, faults)
    world_obj = load_world(world)
    if config.explore.max_steps is None:  # the harness's cap, written to config.yaml
        config.explore.max_steps = step_cap(config.explore, world_obj.free_region.area)
    recorder = MissionRecorder(snapshot_every=GIF_EVERY_STEPS if gif else STORY_EVERY_STEPS)
    mission = Mission(world_obj, config, recorder)
    live = make_live_view(rrd_path, viewer, config.rerun, name=world_obj.name)
    t0 = time.perf_counter()
    with live_closed(live), tqdm(
        total=config.explore.max_steps,
        disable=not progress,
        unit="step",
        desc=f"{world_obj.name}/{config.explore.strategy}",
        leave=False,
    ) as bar:

        def on_step(m: Mission) -> None:
            live.log_mission_step(m)
            bar.update(1)
            if m.state.step % 10 == 0:
                bar.set_postfix(coverage=f"{m.coverage.coverage:.3f}")

        mission.run(config.explore.max_steps, on_step=on_step)
    metrics = mission_metrics(mission, world_obj, time.perf_counter() - t0)
    with atomic_folder(out_dir) as folder:
        write_run_folder(folder, mission, metrics, gif)
    return metrics
