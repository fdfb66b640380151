"""The SLAM's response to injected faults, for metrics.json (evaluation side: reads the truth).

* ``fault_counts``: what the simulator did (lost scans, slip spikes) and what the mapper saw.
* ``false_closures``: the back end's verdict on each injected closure
  (:meth:`FalseClosureInjector.response`).
* ``kidnap``: the position error of the online estimate against the truth from the kidnap on.
  The robot is *lost* once the error exceeds ``relocalised_within_m``; it has *relocalised* at
  the first later step where the error is back within it, ``by`` a loop closure if the mapper
  accepted one at that step, else by scan matching (the front end dragged it back). A kidnap
  the estimate never noticed beyond the threshold is ``never lost``.
"""

from __future__ import annotations

import numpy as np

from gnt_slam.sim.simulator import KidnapEvent


def position_errors_m(steps, first_step: int) -> tuple[np.ndarray, np.ndarray]:
    """(step indices, |t_map - t_world| [m]) of the recorded steps from ``first_step`` on."""
    recs = [r for r in steps if r.step >= first_step]
    k = np.array([r.step for r in recs], dtype=int)
    err = np.array([np.hypot(*(r.T_map_robot[:2] - r.T_world_robot[:2])) for r in recs])
    return k, err


def kidnap_response(event: KidnapEvent, steps, loop_closure_steps: list[int],
                    within_m: float) -> dict:
    """The kidnap's ground truth and the estimate's recovery (module docstring)."""
    k, err = position_errors_m(steps, event.step)
    out = {
        "step": event.step,
        "offset_m": round(float(np.hypot(*(event.T_world_after[:2] - event.T_world_before[:2]))),
                          3),
        "error_after_m": round(float(err[0]), 3) if err.size else None,
        "error_max_m": round(float(err.max()), 3) if err.size else None,
        "error_final_m": round(float(err[-1]), 3) if err.size else None,
        "relocalised": False, "relocalised_step": None, "relocalised_by": None,
    }
    lost = np.flatnonzero(err > within_m)
    if lost.size == 0:
        out.update(relocalised=bool(err.size), relocalised_by="never lost")
        return out
    back = np.flatnonzero(err[lost[0]:] <= within_m)
    if back.size:
        step = int(k[lost[0] + back[0]])
        by = "loop closure" if step in set(loop_closure_steps) else "scan matching"
        out.update(relocalised=True, relocalised_step=step, relocalised_by=by)
    return out


def fault_metrics(mission) -> dict:
    """metrics.json's fault keys of a finished mission."""
    faults = mission.config.sim.faults
    sim, stats = mission.sim, mission.mapper.stats
    kidnaps = [kidnap_response(e, mission.recorder.steps, mission.loop_closure_steps,
                               faults.events.relocalised_within_m) for e in sim.kidnaps]
    return {
        "faults": str(faults.preset),
        "fault_counts": {"scans_lost": sim.scans_lost, "scans_skipped": stats.scans_skipped,
                         "slip_spikes": sim.slip_spikes},
        "false_closures": mission.false_closures.response(mission.mapper),
        "kidnap": kidnaps[0] if kidnaps else None,
    }
