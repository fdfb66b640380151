"""Benchmark outputs: results.csv rows, the summary.md tables, the data behind the figures.

Table cells are ``median [q25–q75]`` over the runs of one world, strategy label and mapping
(seeds); ``(k/n)`` follows when only k of the n runs have the value (e.g. never reached 95 %
coverage, or failed). The **efficiency ratio** (DESIGN.md) of a run is its path_length_to_95_m
divided by that of the ``frontier`` run on the same world, seed and mapping; a row shows the
median over its seeds, '—' when no pair has both values. The "all worlds" block pools every
world's runs (and ratios) per label and mapping.
"""

from __future__ import annotations

import csv
import logging
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gnt_slam.io.tum import read_tum

log = logging.getLogger(__name__)

REFERENCE_LABEL = "frontier"
MISSING = "—"
# (metrics key, column title, number format)
TABLE_METRICS = (
    ("coverage", "coverage", "{:.3f}"),
    ("path_length_to_95_m", "path to 95 % [m]", "{:.1f}"),
    ("steps", "steps", "{:.0f}"),
    ("ate_rmse_m", "ATE SLAM [m]", "{:.3f}"),
    ("ate_rmse_odom_m", "ATE odometry [m]", "{:.3f}"),
    ("finish_overhead", "finish overhead", "{:.2f}"),
    ("leaves_closed_by.unresolved", "leaves unresolved", "{:.0f}"),
    ("collisions", "collisions", "{:.0f}"),
    ("navigation.stops", "navigator stops", "{:.0f}"),
    ("wall_time_s", "wall time [s]", "{:.1f}"),
    ("step_time_ms.mean", "step mean [ms]", "{:.1f}"),
    ("step_time_ms.p95", "step p95 [ms]", "{:.1f}"),
    ("real_time_factor", "real-time factor", "{:.1f}"),
    ("peak_rss_mib", "peak RSS [MiB]", "{:.0f}"),
)
RATIO_FORMAT = "{:.2f}"
IDENTITY_COLUMNS = ("world", "label", "strategy", "ablation", "mapping", "seed")
ERROR_TERMINATION = "failed"


# --- results.csv -------------------------------------------------------------------------------

def csv_row(outcome) -> dict:
    """A RunOutcome as a results.csv row: identity columns, then the metrics.json scalars
    (dicts flattened as ``key.sub``; a failed run has terminated = "failed" and its error)."""
    spec = outcome.spec
    row: dict = dict(zip(IDENTITY_COLUMNS, (spec.world_key, spec.label, spec.strategy,
                                            spec.ablation or "", spec.mapping, spec.seed),
                         strict=True))
    if outcome.metrics is None:
        row.update(terminated=ERROR_TERMINATION, error=outcome.error or "")
        return row
    for key, value in outcome.metrics.items():
        if key in row or isinstance(value, list):
            continue
        if isinstance(value, dict):
            row.update({f"{key}.{k}": v for k, v in value.items() if not isinstance(v, dict)})
        else:
            row[key] = value
    return row


def write_results_csv(path: Path, rows: list[dict]) -> None:
    columns = list(dict.fromkeys(k for row in rows for k in row))
    columns = [c for c in columns if c != "error"] + ["error"]
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(rows)


def _value(row: dict, key: str) -> float | None:
    value = row.get(key)
    if value is None or isinstance(value, str | bool):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def format_stat(values: list[float | None], fmt: str) -> str:
    """``median [q25–q75]`` of the present values, ``(k/n)`` if some are missing, else '—'."""
    present = [v for v in values if v is not None]
    if not present:
        return MISSING
    q25, q50, q75 = np.percentile(present, [25, 50, 75])
    text = f"{fmt.format(q50)} [{fmt.format(q25)}–{fmt.format(q75)}]"
    if len(present) < len(values):
        text += f" ({len(present)}/{len(values)})"
    return text


def efficiency_ratio(row: dict, rows: list[dict]) -> float | None:
    """path_length_to_95_m of ``row`` / that of the frontier run on its world, seed, mapping."""
    if row["label"] == REFERENCE_LABEL:
        return None
    own = _value(row, "path_length_to_95_m")
    for ref in rows:
        if (ref["label"] == REFERENCE_LABEL and ref["world"] == row["world"]
                and ref["seed"] == row["seed"] and ref["mapping"] == row["mapping"]):
            base = _value(ref, "path_length_to_95_m")
            if own is not None and base:
                return own / base
    return None


def _terminations(group: list[dict]) -> str:
    counts = Counter(str(r.get("terminated", "?")) for r in group)
    return ", ".join(f"{n} {kind}" for kind, n in sorted(counts.items()))


def table_markdown(rows: list[dict], all_rows: list[dict]) -> list[str]:
    """One table: a line per (label, mapping) present in ``rows``, in first-seen order."""
    header = ["strategy", "mapping", "runs"] + [t for _, t, _ in TABLE_METRICS]
    header.append("efficiency vs frontier")
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for label, mapping in dict.fromkeys((r["label"], r["mapping"]) for r in rows):
        group = [r for r in rows if r["label"] == label and r["mapping"] == mapping]
        cells = [label, mapping, _terminations(group)]
        cells += [format_stat([_value(r, key) for r in group], fmt)
                  for key, _, fmt in TABLE_METRICS]
        ratios = [efficiency_ratio(r, all_rows) for r in group]
        cells.append(MISSING if label == REFERENCE_LABEL else format_stat(ratios, RATIO_FORMAT))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def summary_markdown(rows: list[dict]) -> str:
    """summary.md: a table per world, then the 'all worlds' block."""
    worlds = list(dict.fromkeys(r["world"] for r in rows))
    seeds = sorted({r["seed"] for r in rows})
    lines = [
        "# Benchmark summary", "",
        f"{len(rows)} runs; worlds: {', '.join(worlds)}; seeds: {', '.join(map(str, seeds))}.",
        "",
        "Cells: median [q25–q75] over seeds; (k/n) when only k of n runs have the value "
        "(95 % coverage never reached, or the run failed). Efficiency vs frontier: "
        "path_length_to_95_m / that of the frontier run on the same world, seed and mapping "
        "(< 1: shorter path than frontier exploration).", "",
    ]
    for world in worlds:
        lines += [f"## {world}", ""]
        lines += table_markdown([r for r in rows if r["world"] == world], rows) + [""]
    lines += ["## all worlds", ""] + table_markdown(rows, rows) + [""]
    return "\n".join(lines)


def write_summary(path: Path, rows: list[dict]) -> Path:
    path.write_text(summary_markdown(rows))
    return path


# --- figure data -------------------------------------------------------------------------------

@dataclass
class PositionErrors:
    """Position error [m] over time of a run's estimate (keyframes) and of raw odometry."""

    t_est_s: np.ndarray
    est_error_m: np.ndarray
    t_odom_s: np.ndarray
    odom_error_m: np.ndarray


def errors_at_stamps(t_s: np.ndarray, poses: np.ndarray, t_gt_s: np.ndarray,
                     poses_gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """||p - p_gt|| at the stamps of ``t_s`` that match a ground-truth stamp (nearest, within
    half a ground-truth period); unmatched stamps are dropped."""
    if len(t_s) == 0 or len(t_gt_s) == 0:
        return np.zeros(0), np.zeros(0)
    tolerance_s = 0.5 * float(np.median(np.diff(t_gt_s))) if len(t_gt_s) > 1 else 1e-6
    idx = np.searchsorted(t_gt_s, t_s)
    lo, hi = np.clip(idx - 1, 0, len(t_gt_s) - 1), np.clip(idx, 0, len(t_gt_s) - 1)
    nearest = np.where(np.abs(t_gt_s[lo] - t_s) <= np.abs(t_gt_s[hi] - t_s), lo, hi)
    ok = np.abs(t_gt_s[nearest] - t_s) <= tolerance_s + 1e-9
    error = np.linalg.norm(poses[ok, :2] - poses_gt[nearest[ok], :2], axis=1)
    return t_s[ok], error


def position_errors(folder: Path) -> PositionErrors | None:
    """Errors over time from a run folder's TUM files, or None if they are missing."""
    names = ("trajectory_gt.tum", "trajectory_est.tum", "trajectory_odom.tum")
    if not all((folder / n).is_file() for n in names):
        return None
    (t_gt, gt), (t_est, est), (t_odom, odom) = (read_tum(folder / n) for n in names)
    return PositionErrors(*errors_at_stamps(t_est, est, t_gt, gt),
                          *errors_at_stamps(t_odom, odom, t_gt, gt))


def write_figures(figures_dir: Path, outcomes: list) -> list[Path]:
    """figures/coverage_<world>.png and figures/ate_<world>.png for every world."""
    from gnt_slam.viz.benchmark import CurveRun, save_ate_figure, save_coverage_figure

    figures_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for world in dict.fromkeys(o.spec.world_key for o in outcomes):
        done = [o for o in outcomes if o.spec.world_key == world and o.metrics is not None]
        curves = [CurveRun(o.spec.label, o.spec.mapping, o.spec.seed,
                           np.asarray(o.metrics.get("coverage_curve") or [], float).reshape(-1, 2))
                  for o in done]
        errors = [(CurveRun(o.spec.label, o.spec.mapping, o.spec.seed, None),
                   position_errors(o.folder)) for o in done]
        written.append(save_coverage_figure(figures_dir / f"coverage_{world}.png", world, curves))
        written.append(save_ate_figure(figures_dir / f"ate_{world}.png", world,
                                       [(run, e) for run, e in errors if e is not None]))
    return written
