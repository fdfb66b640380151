"""The Gap Navigation Tree's configuration (``gnt``): the tree, map-aware primitives and the
chase policy. Part of the one configuration tree of :mod:`gnt_slam.config`, which re-exports
every name here; kept apart because it is one idea of its own.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from gnt_slam.config_section import Section as _Section


class ChaseConfig(_Section):
    """Which open leaf to chase (gnt_slam/explore/chase.py); each rule is an ablation."""

    # defaults from the ablation study of the session notes (issue 12): with the tour the
    # median GNT/frontier path to 95 % was 0.898 against 0.920 without (111 runs: 37 worlds x
    # 3 seeds), and shorter in two earlier studies too; depth-first and no hysteresis were worse
    utility: bool = True  # unseen area behind the gap / path cost; off: nearest leaf by path
    depth_first: bool = False  # finish the leaves descending from the chase in progress first
    room_first: bool = False  # finish the targets in the robot's room first (explore.rooms)
    tour: bool = True  # chase the first leaf of a short tour (greedy + 2-opt) of the best ones
    tour_candidates: int = Field(8, ge=2)  # best leaves in the tour
    tour_nearest: bool = False  # the tour takes in as many nearest by path too (chase.py)
    # the tour's measure: its length; the gain-weighted mean path until each stop is reached
    # (latency); or the sum of both (chase.tour_order)
    tour_objective: Literal["length", "latency", "both"] = "length"
    hysteresis: float = Field(0.5, ge=0.0)  # switch chase only for a (1 + this)x better score
    # a gap hiding less unseen area than this [m^2] is closed by the map (a faux gap: jagged
    # wall, clutter, a doubled wall); about the floor area of the robot's own footprint
    min_hidden_area_m2: float = Field(0.25, ge=0.0)
    # a leaf hides only its occluder's shadow seen from where it was sighted (explore.hidden):
    # unknown space in the open beside it is the frontier search's, not the leaf's
    shadow: bool = True
    # a leaf's gain for the choice is the whole unknown space behind its gap within sensor
    # range (a frontier's measure), not only its shadow's (which still closes faux gaps)
    leaf_gain_behind: bool = False
    # the map's frontiers are targets beside the leaves, worth the unseen area behind them
    # (explore.frontier_targets); off: visited only once no leaf can be chased (a fallback)
    frontiers: bool = True
    # every tree event re-plans the choice at once (every step on a cluttered plan); off: at
    # once for new targets and the chase's own events, else with the next map (_events_due)
    replan_every_event: bool = False


class GntConfig(_Section):
    """Gap Navigation Tree (paper section III) and map-aware primitives."""

    map_aware_primitives: bool = True  # relabel a leaf primitive once the map saw its hidden space
    seen_fraction_primitive: float = Field(0.9, gt=0.0, le=1.0)  # seen share of the wedge
    warmup_steps: int = Field(5, ge=0)  # is_complete() False before this many applies
    frontier_fallback: bool = True  # when the tree has no target, visit any frontier left
    chase_timeout_s: float = Field(60.0, gt=0.0)  # a chase that lasts longer has failed
    max_pushes: int = Field(3, ge=0)  # viewpoint moved further round a gap that stays, at most
    push_factor: float = Field(1.5, gt=1.0)  # each push moves it this much further out
    min_target_distance_m: float = Field(0.5, ge=0.0)  # a gap this close is being crossed
    max_chases_per_place: int = Field(4, ge=1)  # chases started within blacklist_radius_m
    chase: ChaseConfig = ChaseConfig()
