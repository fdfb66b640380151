"""Frontier clusters of the robot's map as chase targets beside the tree's open leaves.

A gap tracks a depth discontinuity the robot has seen. Space the robot has not looked at from
any side -- the corner behind it at the start, a pocket beside a doorway it drove through -- is
hidden by no tracked gap and shows only as a frontier of the map (Yamauchi 1997). Left to the
end, as a fallback once the tree is empty, such frontiers lie scattered over the whole building
and the robot drives back across it for each (GNT's finish overhead, issue 12). Offered as
targets beside the leaves, each is taken when the chase policy's tour passes it.

A frontier is worth the unseen area a robot there could reach with its sensor: the unknown
open cells within sensor range of it, in the unknown components its cells touch (the measure
of :func:`gnt_slam.explore.hidden.space_behind`, applied to a frontier), less the cells an open
leaf already claims as the space behind its gap. A doorway's frontier is its gap's leaf's
business, and the leaf's smaller, shadow-limited measure decides when it is chased; what is
left to a frontier is space no gap explains, so the policy's utility (gain over path cost)
and its tour weigh both kinds of target without counting the same space twice.

A frontier is judged as a leaf is (issue 12: filter targets by what they hide, not by their
size): one whose gain is under the leaves' floor ``gnt.chase.min_hidden_area_m2`` is closed by
the map -- neither a target nor a reason the run is not complete
(``FrontierSearch.frontiers(worth=...)``, ``frontiers_hiding_nothing`` in metrics.json). Such
frontiers are a nook narrower than the robot, unknown slivers beside furniture and ragged
walls: explore_lite's size test keeps them (a 2 m sliver along a shelf is a big frontier), and
on aws_bookstore (seed 0) the robot drove 30 of its last 64 m to them for 0.2 % of coverage.
Measured on the 37 worlds x 3 seeds (GNT): path to 95 % 2,057.8 -> 1,956.0 m in sum, whole
path 2,672.2 -> 2,446.0 m, GNT/frontier median 0.972 -> 0.927, all 111 runs complete.
Frontier exploration itself keeps explore_lite's rule: it is the baseline.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from gnt_slam.explore.hidden import SpaceBehind, crop_layer
from gnt_slam.planning.frontiers import Frontier
from gnt_slam.planning.grid_layers import EIGHT_NEIGHBOURS, labels_in

_NEIGHBOURS_RC = np.array([[dr, dc] for dr in (-1, 0, 1) for dc in (-1, 0, 1)])


def frontier_gain_m2(grid, frontier: Frontier, r_max_m: float,
                     claimed: list[SpaceBehind] = ()) -> float:
    """Unknown open area [m^2] in a window of half-side ``r_max_m`` round the frontier's
    nearest cell, in the unknown components (8-neighbour) that the frontier's cells or their
    neighbours belong to (a frontier cell beside a wall is itself too close to it to be open),
    and not in the space ``claimed`` behind the open leaves' gaps."""
    res = grid.resolution_m
    n = int(math.ceil(r_max_m / res)) + 1
    centre = grid.world_to_cell(np.asarray(frontier.nearest_xy).reshape(1, 2))[0]
    lo, hi = centre - n, centre + n + 1
    unknown = crop_layer(grid.open_unknown, lo, hi, True)
    labels, _ = ndimage.label(unknown, structure=EIGHT_NEIGHBOURS)
    cells = (grid.world_to_cell(frontier.cells_xy)[:, None, :] + _NEIGHBOURS_RC - lo)
    cells = cells.reshape(-1, 2)
    inside = ((cells >= 0) & (cells < labels.shape)).all(axis=1)
    touched = np.unique(labels[cells[inside, 0], cells[inside, 1]])
    touched = touched[touched > 0]
    if len(touched) == 0:
        return 0.0
    gain = labels_in(labels, touched)
    for space in claimed:  # the overlap of the two windows
        space_lo = space.lo_in(grid)
        a, b = np.maximum(lo, space_lo), np.minimum(hi, space_lo + space.mask.shape)
        if (b > a).all():
            gain[a[0] - lo[0]:b[0] - lo[0], a[1] - lo[1]:b[1] - lo[1]] &= ~space.mask[
                a[0] - space_lo[0]:b[0] - space_lo[0], a[1] - space_lo[1]:b[1] - space_lo[1]]
    return float(gain.sum()) * res * res
