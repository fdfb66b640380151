"""`gnt-slam benchmark`: every world x strategy x mapping x seed in worker processes.

Each combination is one ordinary run folder ``<out>/runs/<world>/<label>/<mapping>/seed<k>``
written by :func:`gnt_slam.explore.run.run_explore` (atomically, so a folder that has
``metrics.json`` is finished). Re-invoking the same command skips finished runs and re-reads
their metrics, so an interrupted benchmark resumes where it stopped. A run that raises is logged
and recorded as ``terminated = "failed"`` with its error (it is retried by the next invocation).

The runs go to a local process pool (``--workers``, one core each), or with
``--scheduler tcp://HOST:PORT`` to a dask.distributed cluster (:mod:`gnt_slam.eval.dask_runner`);
both give the same run folders and results, bit for bit apart from wall-clock fields.

``--faults P`` gives every run the fault preset P (``sim.faults``, config.FAULT_PRESETS); give a
benchmark with faults its own ``--out``, since the run folders do not name the preset.

Ablations add GNT rows labelled ``gnt[<ablation>]``: ``no-map-primitives`` turns off
``gnt.map_aware_primitives``; ``round-covariance`` sets ``explore.round_covariance`` (the fixed
round covariance the paper argues against, in place of Gamma); ``no-utility``, ``no-tour`` and
``no-hysteresis`` turn off, ``depth-first`` and ``room-first`` turn on, one rule of the chase
policy (``gnt.chase``, :mod:`gnt_slam.explore.chase`); ``no-shadow`` counts a leaf's whole wedge as
what it hides, not only its occluder's shadow (``gnt.chase.shadow``,
:mod:`gnt_slam.explore.hidden`); ``no-frontiers`` offers the map's frontiers only once no leaf
can be chased, as a fallback (``gnt.chase.frontiers``, :mod:`gnt_slam.explore.frontier_targets`);
``tour-nearest`` adds the nearest targets to the tour's best (``gnt.chase.tour_nearest``);
``tour-latency`` and ``tour-both`` order the tour by its gain-weighted mean arrival, or by that
plus its length, instead of its length (``gnt.chase.tour_objective``).

Outputs: ``results.csv``, ``summary.md``, ``figures/coverage_<world>.png``,
``figures/ate_<world>.png`` and ``benchmark.json`` (how many runs were executed, skipped, failed).
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import os
import traceback
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from gnt_slam.config import GntSlamConfig, dump_config
from gnt_slam.determinism import init_worker
from gnt_slam.errors import ConfigError
from gnt_slam.eval.summary import csv_row, write_figures, write_results_csv, write_summary
from gnt_slam.explore.run import resolve_config
from gnt_slam.io.run_folder import write_json
from gnt_slam.world.loader import GENERATED_PREFIX, resolve_world_path

log = logging.getLogger(__name__)

STRATEGIES = ("gnt", "frontier")
MAPPINGS = ("slam", "odometry", "ground-truth")
ABLATIONS = ("no-map-primitives", "round-covariance", "no-utility", "depth-first", "room-first",
             "no-tour", "no-hysteresis", "no-shadow", "no-frontiers", "tour-nearest",
             "tour-latency", "tour-both")
ABLATED_STRATEGY = "gnt"


@dataclass(frozen=True)
class RunSpec:
    """One benchmark run; ``world`` is what load_world takes, ``world_key`` names folders/tables."""

    world: str
    world_key: str
    strategy: str
    mapping: str
    seed: int
    ablation: str | None = None

    @property
    def label(self) -> str:
        return f"{self.strategy}[{self.ablation}]" if self.ablation else self.strategy

    def folder(self, out_dir: Path) -> Path:
        return out_dir / "runs" / self.world_key / self.label / self.mapping / f"seed{self.seed}"


@dataclass
class RunOutcome:
    """A run's metrics (None if it failed), its error message, and whether it ran this time."""

    spec: RunSpec
    folder: Path
    metrics: dict | None
    error: str | None = None
    executed: bool = False
    traceback: str | None = None


@dataclass
class BenchmarkResult:
    outcomes: list[RunOutcome] = field(default_factory=list)
    summary_path: Path | None = None

    def count(self, executed: bool | None = None, failed: bool | None = None) -> int:
        return sum(1 for o in self.outcomes
                   if (executed is None or o.executed == executed)
                   and (failed is None or (o.metrics is None) == failed))


# --- parsing the command line ------------------------------------------------------------------

def _items(spec: str, what: str) -> list[str]:
    items = [s.strip() for s in spec.split(",") if s.strip()]
    if not items:
        raise ConfigError(f"--{what}: empty list {spec!r}")
    return items


def parse_seeds(spec: str) -> list[int]:
    """``"0-4"``, ``"0,2,5"`` or a mix (``"0-2,7"``) -> sorted unique seeds."""
    seeds: set[int] = set()
    for item in _items(spec, "seeds"):
        lo, sep, hi = item.partition("-")
        if not lo.isdigit() or (sep and not hi.isdigit()):
            raise ConfigError(f"--seeds: bad item {item!r} in {spec!r} (use e.g. 0-4 or 0,2,5)")
        first, last = int(lo), int(hi) if sep else int(lo)
        if last < first:
            raise ConfigError(f"--seeds: empty range {item!r} (end before start)")
        seeds.update(range(first, last + 1))
    return sorted(seeds)


def parse_choices(spec: str, allowed: tuple[str, ...], what: str, allow_empty=False) -> list[str]:
    """A comma list whose items are all in ``allowed`` (order kept, duplicates dropped)."""
    if allow_empty and not spec.strip():
        return []
    items = list(dict.fromkeys(_items(spec, what)))
    bad = [i for i in items if i not in allowed]
    if bad:
        raise ConfigError(f"--{what}: unknown {bad[0]!r} (choose from {', '.join(allowed)})")
    return items


def parse_worlds(spec: str) -> list[tuple[str, str]]:
    """(load_world argument, key) pairs; ``generated:N`` expands to generated:0..N-1."""
    worlds: list[tuple[str, str]] = []
    for item in _items(spec, "worlds"):
        if item.startswith(GENERATED_PREFIX):
            count = item[len(GENERATED_PREFIX):]
            if not count.isdigit() or int(count) < 1:
                raise ConfigError(f"--worlds: {item!r} needs a count N >= 1 (generated:N)")
            worlds += [(f"{GENERATED_PREFIX}{k}", f"generated_{k}") for k in range(int(count))]
            continue
        path = resolve_world_path(item)  # WorldError for unknown names and missing files
        is_file = item.endswith((".yaml", ".yml")) or Path(item).exists()
        worlds.append((str(path.resolve()) if is_file else item, path.stem))
    keys = [k for _, k in worlds]
    duplicates = sorted({k for k in keys if keys.count(k) > 1})
    if duplicates:
        raise ConfigError(f"--worlds: world {duplicates[0]!r} is listed twice")
    return worlds


def plan_runs(worlds: str, strategies: str, mappings: str, seeds: str,
              ablations: str) -> list[RunSpec]:
    """Every combination, in table order: world, strategy label, mapping, seed."""
    labels = [(s, None) for s in parse_choices(strategies, STRATEGIES, "strategies")]
    ablated = parse_choices(ablations, ABLATIONS, "ablations", allow_empty=True)
    after = next((i + 1 for i, (s, _) in enumerate(labels) if s == ABLATED_STRATEGY), len(labels))
    labels[after:after] = [(ABLATED_STRATEGY, a) for a in ablated]  # gnt[...] rows follow gnt
    return [RunSpec(world, key, strategy, mapping, seed, ablation)
            for world, key in parse_worlds(worlds)
            for strategy, ablation in labels
            for mapping in parse_choices(mappings, MAPPINGS, "mappings")
            for seed in parse_seeds(seeds)]


def run_config(spec: RunSpec, config_path: Path | None, max_steps: int | None,
               faults: str | None = None) -> GntSlamConfig:
    """The resolved config of one run, with its fault preset and ablation applied."""
    config = resolve_config(config_path, spec.strategy, spec.mapping, spec.seed, max_steps,
                            faults=faults)
    if spec.ablation == "no-map-primitives":
        config.gnt.map_aware_primitives = False
    elif spec.ablation == "round-covariance":
        config.explore.round_covariance = True
    elif spec.ablation == "no-utility":
        config.gnt.chase.utility = False
    elif spec.ablation == "depth-first":
        config.gnt.chase.depth_first = True
    elif spec.ablation == "room-first":
        config.gnt.chase.room_first = True
    elif spec.ablation == "no-tour":
        config.gnt.chase.tour = False
    elif spec.ablation == "no-hysteresis":
        config.gnt.chase.hysteresis = 0.0
    elif spec.ablation == "no-shadow":
        config.gnt.chase.shadow = False
    elif spec.ablation == "no-frontiers":
        config.gnt.chase.frontiers = False
    elif spec.ablation == "tour-nearest":
        config.gnt.chase.tour_nearest = True
    elif spec.ablation in ("tour-latency", "tour-both"):
        config.gnt.chase.tour_objective = spec.ablation.removeprefix("tour-")
    return config


# --- running -----------------------------------------------------------------------------------

def execute_run(spec: RunSpec, config: GntSlamConfig,
                folder: Path) -> tuple[dict | None, str | None, str | None]:
    """Worker entry point: one run_explore -> (metrics, None, None), or on an exception
    (None, one-line error, traceback)."""
    from gnt_slam.explore.run import run_explore

    try:
        metrics = run_explore(world=spec.world, strategy=spec.strategy, mapping=spec.mapping,
                              seed=spec.seed, config=config, out_dir=folder, gif=False,
                              progress=False)
        return metrics, None, None
    except Exception as err:  # a failed run is recorded, not fatal to the benchmark
        return None, f"{type(err).__name__}: {err}", traceback.format_exc()


def read_finished(folder: Path, config: GntSlamConfig) -> dict | None:
    """metrics.json of a finished run folder, or None when the run still has to be made."""
    metrics_path = folder / "metrics.json"
    if not metrics_path.is_file():
        return None
    try:
        metrics = json.loads(metrics_path.read_text())
    except (OSError, ValueError) as err:
        log.warning("%s: unreadable (%s); the run is made again", metrics_path, err)
        return None
    config_path = folder / "config.yaml"
    if config_path.is_file() and config_path.read_text() != dump_config(config):
        log.warning("%s was made with a different config; delete it to re-run it", folder)
    return metrics


def _pool_context():
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def execute_runs(jobs: list[tuple[RunSpec, GntSlamConfig]], out_dir: Path, workers: int,
                 progress: bool, scheduler: str | None = None,
                 connect_timeout_s: float | None = None) -> list[RunOutcome]:
    """Finished runs are re-read; the others run in a local process pool, or as Dask tasks on
    the cluster of ``scheduler``. The progress bar moves as runs finish. Outcomes in job order."""
    outcomes: dict[RunSpec, RunOutcome] = {}
    pending = []
    for spec, config in jobs:
        metrics = read_finished(spec.folder(out_dir), config)
        if metrics is not None:
            outcomes[spec] = RunOutcome(spec, spec.folder(out_dir), metrics)
        else:
            pending.append((spec, config))
    log.info("%d runs: %d finished, %d to run", len(jobs), len(outcomes), len(pending))
    with ExitStack() as stack:
        client = None
        if pending and scheduler is not None:  # connect first: a clear error before any bar
            from gnt_slam.eval.dask_runner import connect

            client = stack.enter_context(connect(scheduler, connect_timeout_s))
        with tqdm(total=len(jobs), initial=len(outcomes), disable=not progress, unit="run",
                  desc="benchmark") as bar:
            for spec, metrics, error, trace in _finish(pending, out_dir, workers, client):
                outcomes[spec] = _outcome(spec, spec.folder(out_dir), metrics, error, trace)
                bar.update(1)
    return [outcomes[spec] for spec, _ in jobs]


def _finish(pending: list[tuple[RunSpec, GntSlamConfig]], out_dir: Path, workers: int,
            client) -> Iterator[tuple]:
    if not pending:
        return iter(())
    if client is None:
        return run_in_pool(pending, out_dir, workers)
    from gnt_slam.eval.dask_runner import run_on_cluster

    return run_on_cluster(pending, out_dir, client)


def run_in_pool(pending: list[tuple[RunSpec, GntSlamConfig]], out_dir: Path,
                workers: int) -> Iterator[tuple]:
    """Yield (spec, metrics, error, traceback) as the local process pool finishes each run."""
    context = _pool_context()
    with ProcessPoolExecutor(max_workers=min(workers, len(pending)), mp_context=context,
                             initializer=init_worker,
                             initargs=(context.Value("i", 0),)) as pool:
        futures = {pool.submit(execute_run, spec, config, spec.folder(out_dir)): spec
                   for spec, config in pending}
        for future in as_completed(futures):
            try:
                result = future.result()
            except Exception as err:  # the worker process itself died (e.g. a native crash)
                result = None, f"worker died: {type(err).__name__}: {err}", None
            yield (futures[future], *result)


def _outcome(spec: RunSpec, folder: Path, metrics: dict | None, error: str | None,
             trace: str | None) -> RunOutcome:
    if error is not None:
        log.error("run %s failed: %s", folder, error)
        log.debug("%s", trace)
    return RunOutcome(spec, folder, metrics, error, True, trace)


# --- outputs -----------------------------------------------------------------------------------

def benchmark(worlds: str, strategies: str = "gnt,frontier", mappings: str = "slam",
              seeds: str = "0-2", ablations: str = "", config_path: Path | None = None,
              out_dir: Path = Path("runs/benchmark"), workers: int | None = None,
              max_steps: int | None = None, progress: bool = False,
              scheduler: str | None = None,
              connect_timeout_s: float | None = None,
              faults: str | None = None) -> BenchmarkResult:
    """Run (or resume) the benchmark and write every output; returns the run outcomes.
    With ``scheduler`` (``tcp://HOST:PORT``) the runs are Dask tasks on that cluster."""
    if scheduler is not None and workers is not None:
        raise ConfigError("--workers is for the local pool; with --scheduler the cluster's "
                          "workers run the benchmark (start them with dask worker)")
    workers = (os.cpu_count() or 1) if workers is None else workers
    if workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {workers}")
    specs = plan_runs(worlds, strategies, mappings, seeds, ablations)
    jobs = [(spec, run_config(spec, config_path, max_steps, faults)) for spec in specs]
    out_dir.mkdir(parents=True, exist_ok=True)
    result = BenchmarkResult(execute_runs(jobs, out_dir, workers, progress, scheduler,
                                          connect_timeout_s))
    rows = [csv_row(o) for o in result.outcomes]
    write_results_csv(out_dir / "results.csv", rows)
    result.summary_path = write_summary(out_dir / "summary.md", rows)
    write_figures(out_dir / "figures", result.outcomes)
    write_json(out_dir / "benchmark.json", {
        "runs": len(result.outcomes), "executed": result.count(executed=True),
        "skipped": result.count(executed=False), "failed": result.count(failed=True),
        "failures": [{"run": str(o.folder), "error": o.error, "traceback": o.traceback}
                     for o in result.outcomes if o.metrics is None]})
    return result


def run_benchmark(worlds: str, strategies: str, mappings: str, seeds: str, ablations: str,
                  config_path: Path | None, out_dir: Path, workers: int | None,
                  max_steps: int | None, progress: bool, scheduler: str | None = None,
                  connect_timeout_s: float | None = None, faults: str | None = None) -> Path:
    """The CLI's entry point: :func:`benchmark`, returning the path of summary.md."""
    result = benchmark(worlds, strategies, mappings, seeds, ablations, config_path,
                       Path(out_dir), workers, max_steps, progress, scheduler, connect_timeout_s,
                       faults)
    return result.summary_path
