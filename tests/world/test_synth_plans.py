"""benchmarks/synth_plans.py: plans with clutter that load as map_server worlds and keep the
generated plan's reachable space."""

import importlib.util
from pathlib import Path

import numpy as np
from scipy import ndimage

from gnt_slam.world import load_world

_SPEC = importlib.util.spec_from_file_location(
    "synth_plans", Path(__file__).resolve().parents[2] / "benchmarks" / "synth_plans.py")
synth = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(synth)


def test_a_synthetic_plan_loads_with_furniture_and_its_space_reachable(tmp_path):
    occupied, building, origin, start = synth.synth_plan(801, n_rooms=6)
    plain, plain_origin = synth.generate_world(801, n_rooms=6, loops=1, min_room_m=2.0,
                                               max_room_m=6.0).occupancy_raster(0.05)
    np.testing.assert_allclose(origin, plain_origin)
    added = occupied & ~plain
    pieces, n = ndimage.label(added & ~ndimage.binary_dilation(plain, iterations=2))
    assert n >= 1  # furniture, apart from the ragged walls
    start_rc = tuple(((start - origin) / 0.05).astype(int)[::-1])
    # the ragged walls shave a few per cent off the rooms, furniture at most 3 %: a blocked
    # door would cut off a room
    assert synth._reachable(occupied, start_rc).sum() >= 0.9 * synth._reachable(
        plain, start_rc).sum()
    path = tmp_path / "synth_801.yaml"
    synth.write_plan(path, occupied, building, origin, start)
    world = load_world(path)
    assert world.raster is not None and world.is_free(start[None], 0.2)[0]
    np.testing.assert_array_equal(world.raster.occupied, occupied)
