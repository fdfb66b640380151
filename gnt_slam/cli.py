"""`gnt-slam` command line: wiring only. The library functions do the work.

The one error boundary (:func:`main`): a :class:`GntSlamError` or a usage error (unknown option,
bad value) is printed as one line and exits 2; anything else is a bug and shows its traceback.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from gnt_slam.determinism import pin_to_one_core
from gnt_slam.errors import GntSlamError

app = typer.Typer(
    help="Gap Navigation Tree exploration on a GTSAM/open3d pose-graph SLAM.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts are plain: "[config: gnt]", "[/odom ...]" print as written
)


# rerun options shared by explore and slam
RrdOption = Annotated[Path | None, typer.Option(help="Record the run to this rerun .rrd file.")]
ViewerOption = Annotated[
    bool, typer.Option("--viewer", help="Stream the run to a spawned rerun viewer.")]


@app.command()
def worlds(
    render: Annotated[
        Path | None, typer.Option(help="Write a PNG of every world with its start pose here.")
    ] = None,
) -> None:
    """List the built-in worlds with their size and a one-line description."""
    from gnt_slam.world.registry import builtin_worlds, render_worlds

    for info in builtin_worlds():
        typer.echo(f"{info.name:16s} {info.size_text:>14s}  {info.description}")
    if render is not None:
        for path in render_worlds(render):
            typer.echo(f"wrote {path}")


@app.command()
def explore(
    world: Annotated[str, typer.Option(help="Built-in world name or path to a world YAML.")],
    strategy: Annotated[
        str | None, typer.Option(help="gnt or frontier [config: gnt].")
    ] = None,
    mapping: Annotated[
        str | None, typer.Option(help="slam, odometry or ground-truth [config: slam].")
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Seed of every random draw [config: 0].")] = None,
    config: Annotated[Path | None, typer.Option(help="YAML config (partial trees ok).")] = None,
    out: Annotated[Path, typer.Option(help="Run folder to write.")] = Path("runs/explore"),
    max_steps: Annotated[int | None, typer.Option(help="Step cap (overrides config).")] = None,
    gif: Annotated[bool, typer.Option("--gif", help="Also write exploration.gif.")] = False,
    return_home: Annotated[
        bool, typer.Option("--return-home", help="Drive back to the start when done.")
    ] = False,
    max_path_m: Annotated[
        float | None, typer.Option(help="Stop at this path length [m] (by odometry).")
    ] = None,
    rrd: RrdOption = None,
    viewer: ViewerOption = False,
    faults: Annotated[
        str | None, typer.Option(help="Fault preset: none, realistic or harsh [config].")
    ] = None,
) -> None:
    """Explore a world with a strategy and a mapper; write a run folder."""
    pin_to_one_core()  # repeatable: before GTSAM and open3d load (gnt_slam/determinism.py)
    from gnt_slam.explore.run import run_explore

    metrics = run_explore(
        world=world, strategy=strategy, mapping=mapping, seed=seed, config_path=config,
        out_dir=out, max_steps=max_steps, gif=gif, progress=True,
        return_home=return_home or None, max_path_m=max_path_m, rrd_path=rrd, viewer=viewer,
        faults=faults,
    )
    typer.echo(
        f"{metrics['terminated']}: coverage {metrics['coverage']:.3f}, "
        f"path {metrics['path_length_m']:.1f} m, {metrics['steps']} steps -> {out}"
    )


@app.command()
def benchmark(
    worlds: Annotated[str, typer.Option(help="Comma list: names, files or generated:N.")],
    out: Annotated[Path, typer.Option(help="Benchmark folder (resumable).")],
    strategies: Annotated[str, typer.Option(help="Comma list of strategies.")] = "gnt,frontier",
    mappings: Annotated[str, typer.Option(help="Comma list of mappings.")] = "slam",
    seeds: Annotated[str, typer.Option(help="Seeds, e.g. 0-4 or 0,2,5.")] = "0-2",
    ablations: Annotated[
        str, typer.Option(help="Comma list: no-map-primitives, round-covariance, no-utility, "
                          "depth-first, room-first, no-tour, no-hysteresis, no-shadow, "
                          "no-frontiers, tour-nearest, tour-latency, tour-both.")
    ] = "",
    config: Annotated[Path | None, typer.Option(help="YAML config for every run.")] = None,
    workers: Annotated[int | None, typer.Option(help="Worker processes (default: cores).")] = None,
    max_steps: Annotated[int | None, typer.Option(help="Step cap per run.")] = None,
    scheduler: Annotated[
        str | None, typer.Option(help="Dask scheduler (tcp://HOST:PORT): run there, not locally.")
    ] = None,
    connect_timeout: Annotated[
        float | None, typer.Option(help="Seconds to reach the scheduler and a worker [10].")
    ] = None,
    faults: Annotated[
        str | None, typer.Option(help="Fault preset of every run: none, realistic, harsh.")
    ] = None,
) -> None:
    """Run every world x strategy x mapping x seed combination; write CSV, summary, figures."""
    from gnt_slam.eval.benchmark import run_benchmark

    summary_path = run_benchmark(
        worlds=worlds, strategies=strategies, mappings=mappings, seeds=seeds,
        ablations=ablations, config_path=config, out_dir=out, workers=workers,
        max_steps=max_steps, progress=True, scheduler=scheduler,
        connect_timeout_s=connect_timeout, faults=faults,
    )
    typer.echo(f"summary: {summary_path}")


@app.command()
def slam(
    log: Annotated[
        Path | None, typer.Option(help="CARMEN log (.clf, .clf.gz, .clf.bz2).")
    ] = None,
    bag: Annotated[
        Path | None, typer.Option(help="ROS 1 .bag, or ROS 2 bag folder / .db3 / .mcap.")
    ] = None,
    scan_topic: Annotated[str, typer.Option(help="Bag: sensor_msgs/LaserScan topic.")] = "/scan",
    odom_topic: Annotated[
        str | None,
        typer.Option(help="Bag: nav_msgs/Odometry or tf topic [/odom if present, else /tf]."),
    ] = None,
    odom_frame: Annotated[str, typer.Option(help="Bag, tf odometry: parent frame.")] = "odom",
    base_frame: Annotated[str, typer.Option(help="Bag, tf odometry: child frame.")] = "base_link",
    out: Annotated[Path, typer.Option(help="Output folder.")] = Path("runs/slam"),
    config: Annotated[Path | None, typer.Option(help="YAML config.")] = None,
    max_scans: Annotated[int | None, typer.Option(help="Process only the first N scans.")] = None,
    relations: Annotated[
        Path | None, typer.Option(help="Ground-truth relations (Kümmerle et al. 2009).")
    ] = None,
    rrd: RrdOption = None,
    viewer: ViewerOption = False,
) -> None:
    """SLAM on a real CARMEN log or ROS bag; write trajectories, pose graph, maps and figures."""
    if (log is None) == (bag is None):
        raise typer.BadParameter("give exactly one of --log FILE or --bag PATH",
                                 param_hint="'--log' / '--bag'")
    pin_to_one_core()  # repeatable: before GTSAM and open3d load (gnt_slam/determinism.py)
    from gnt_slam.eval.log_slam import run_log_slam
    from gnt_slam.io.rosbag import BagTopics

    topics = None if bag is None else BagTopics(scan_topic, odom_topic, odom_frame, base_frame)
    metrics = run_log_slam(log if log is not None else bag, out, config_path=config,
                           max_scans=max_scans, progress=True, relations_path=relations,
                           bag_topics=topics, rrd_path=rrd, viewer=viewer)
    typer.echo(
        f"{metrics['scans']} scans, {metrics['keyframes']} keyframes, "
        f"{metrics['loop_closures_accepted']} loop closures, "
        f"{metrics['wall_time_s']:.1f} s -> {out}"
    )
    if relations is not None:
        typer.echo(f"mean translational relation error {metrics['relation_trans_mean_m']:.3f} m")


def _click_exception_types() -> tuple[type[Exception], ...]:
    """The ClickException classes this typer raises: its vendored click's (typer >= 0.25), or
    click's own (older typer), found from typer's own BadParameter rather than assumed."""
    types = {c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException"}
    try:
        import click

        types.add(click.ClickException)
    except ImportError:
        pass
    return tuple(types)


def _usage_line(exc: Exception) -> str:
    """A click usage error as one line: ``gnt-slam explore: error: No such option: --wrold``."""
    ctx = getattr(exc, "ctx", None)
    where = ctx.command_path if ctx is not None else "gnt-slam"
    message = " ".join(line.strip() for line in exc.format_message().splitlines() if line.strip())
    hint = f" (see '{where} --help')" if ctx is not None else ""
    return f"{where}: error: {message}{hint}"


def main(argv: list[str] | None = None) -> int:
    """Entry point with the one error boundary: GntSlamError -> one line, exit 2; a usage
    error (unknown option, bad value) -> one line, click's exit code (2); Ctrl-C -> 130."""
    try:
        code = app(args=argv, prog_name="gnt-slam", standalone_mode=False)
    except GntSlamError as err:
        print(f"gnt-slam: error: {err}", file=sys.stderr)
        return 2
    except _click_exception_types() as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # bare `gnt-slam`: the help text
            exc.show()
        else:
            print(_usage_line(exc), file=sys.stderr)
        return exc.exit_code
    except (typer.Abort, KeyboardInterrupt):
        print("gnt-slam: interrupted", file=sys.stderr)
        return 130
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return code if isinstance(code, int) else 0


if __name__ == "__main__":
    sys.exit(main())
