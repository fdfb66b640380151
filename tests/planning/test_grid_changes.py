"""CellChanges against a brute-force replay of every grid version."""

import numpy as np

from gnt_slam.planning.grid_changes import BLOCK_CELLS, CellChanges, Footprint

RES = 0.1


def _read(grid, global_rc):
    """Values of (state, mask) at global cells, the fills outside the grid."""
    state, mask, off = grid
    rc = global_rc - off
    h, w = state.shape
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
    s = np.full(len(rc), -1, np.int8)
    m = np.ones(len(rc), bool)
    s[inside] = state[rc[inside, 0], rc[inside, 1]]
    m[inside] = mask[rc[inside, 0], rc[inside, 1]]
    return s, m


def _grids(seed, n=12):
    """A growing grid on a chunk lattice, a few cells changed per version."""
    rng = np.random.default_rng(seed)
    off = np.array([0, 0])
    state = np.full((8, 8), -1, np.int8)
    mask = np.ones((8, 8), bool)
    out = []
    for _ in range(n):
        if rng.random() < 0.3:  # grow by a chunk of 4 cells on some side
            grow = rng.integers(0, 2, size=4) * 4  # top, bottom, left, right
            state = np.pad(state, ((grow[0], grow[1]), (grow[2], grow[3])), constant_values=-1)
            mask = np.pad(mask, ((grow[0], grow[1]), (grow[2], grow[3])), constant_values=True)
            off = off - np.array([grow[0], grow[2]])
        k = rng.integers(0, 6)
        r, c = rng.integers(0, state.shape[0], k), rng.integers(0, state.shape[1], k)
        state[r, c] = rng.choice([-1, 0, 100], k)
        mask[rng.integers(0, state.shape[0], k), rng.integers(0, state.shape[1], k)] ^= True
        out.append((state.copy(), mask.copy(), off.copy()))
    return out


def test_changed_since_equals_a_replay_of_every_version():
    """Footprints made along the way (kept across growth of the grid) are checked at every
    later version against a replay: did any version after theirs change one of their cells?"""
    for seed in range(20):
        grids = _grids(seed)
        changes = CellChanges()
        rng = np.random.default_rng(100 + seed)
        footprints = []  # (version made, cells, Footprint)
        for v, (state, mask, off) in enumerate(grids, start=1):
            origin_xy = off[::-1] * RES
            assert changes.observe(v, origin_xy, RES, (state, mask), (-1, True)) == (v > 1)
            cells = np.column_stack([rng.integers(off[0] - 3, off[0] + state.shape[0] + 3, 5),
                                     rng.integers(off[1] - 3, off[1] + state.shape[1] + 3, 5)])
            footprints.append((v, cells, Footprint(cells)))
            # the same cells as blocks: every cell of their blocks counts
            blocks = np.unique(cells // BLOCK_CELLS, axis=0)
            in_blocks = (blocks[:, None, :] * BLOCK_CELLS + np.stack(np.meshgrid(
                np.arange(BLOCK_CELLS), np.arange(BLOCK_CELLS), indexing="ij"),
                -1).reshape(1, -1, 2)).reshape(-1, 2)
            local = cells - off
            footprints.append((v, in_blocks, changes.blocks([(local[:, 0], local[:, 1])])))
            # ... and given as a window's mask: the same blocks
            lo = local.min(axis=0)
            window = np.zeros(tuple(local.max(axis=0) - lo + 1), dtype=bool)
            window[local[:, 0] - lo[0], local[:, 1] - lo[1]] = True
            as_window = changes.blocks(windows=[(lo, window)])
            np.testing.assert_array_equal(as_window.blocks_rc, footprints[-1][2].blocks_rc)
            for since, cells, footprint in footprints:
                replay = any(any((a != b).any() for a, b in
                                 zip(_read(grids[u], cells), _read(grids[u - 1], cells),
                                     strict=True)) for u in range(since, v))
                assert changes.changed_since(since, footprint) == replay


def test_a_grid_that_does_not_continue_the_history_changes_everything():
    changes = CellChanges()
    state, mask = np.zeros((4, 4), np.int8), np.zeros((4, 4), bool)
    changes.observe(1, np.zeros(2), RES, (state, mask), (-1, True))
    assert not changes.changed_since(1, Footprint(np.array([[0, 0]])))
    # shrunk: the history restarts at version 2
    assert not changes.observe(2, np.zeros(2), RES, (state[:2], mask[:2]), (-1, True))
    assert changes.changed_since(1, Footprint(np.array([[0, 0]])))
    assert not changes.changed_since(2, Footprint(np.array([[0, 0]])))
    # an origin off the lattice
    assert not changes.observe(3, np.array([0.05, 0.0]), RES, (state, mask), (-1, True))
