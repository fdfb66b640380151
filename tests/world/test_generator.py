"""Seeded random floor plans: deterministic, connected, free start, loops."""

import networkx as nx
import numpy as np
import pytest

from gnt_slam.errors import WorldError
from gnt_slam.world.generator import generate_world, spanning_doors


@pytest.mark.parametrize("seed", range(8))
def test_generated_world_is_connected_with_free_start(seed):
    world = generate_world(seed, n_rooms=7, loops=1)
    assert world.free_region.geom_type == "Polygon"
    assert world.is_free(world.start[None, :2], clearance_m=0.3)[0]


def test_generator_is_deterministic():
    a, b = generate_world(5), generate_world(5)
    np.testing.assert_array_equal(a.segments_xy, b.segments_xy)
    assert not np.array_equal(a.segments_xy, generate_world(6).segments_xy)


def test_doors_form_a_spanning_tree_plus_loops():
    rng = np.random.default_rng(0)
    cells = {(r, c) for r in range(3) for c in range(3)}
    for loops in (0, 2):
        doors = spanning_doors(cells, loops, rng)
        graph = nx.Graph([tuple(d) for d in doors])
        assert nx.is_connected(graph) and graph.number_of_nodes() == 9
        assert graph.number_of_edges() == 8 + loops


def test_bad_generator_arguments():
    with pytest.raises(WorldError):
        generate_world(0, n_rooms=0)
