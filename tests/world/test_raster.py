"""map_server worlds: ROS semantics, outside = wall, any-pixel rule, same ranges as polygons."""

import numpy as np
import pytest
import yaml
from PIL import Image

from gnt_slam.config import LaserConfig
from gnt_slam.errors import WorldError
from gnt_slam.sim.laser import Laser
from gnt_slam.world import load_world

RES = 0.05


def save_map(tmp_path, occupied_up, *, negate=0, origin=(0.0, 0.0, 0.0), start=None, **extra):
    """Write occupied (row 0 = bottom) as a PGM + map_server YAML; returns the YAML path."""
    values = np.where(np.flipud(occupied_up), 0, 254).astype(np.uint8)
    if negate:
        values = 255 - values
    Image.fromarray(values).save(tmp_path / "map.pgm")
    doc = {"image": "map.pgm", "resolution": RES, "origin": list(origin), "negate": negate,
           "occupied_thresh": 0.65, "free_thresh": 0.196, **extra}
    if start is not None:
        doc["start"] = list(start)
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def laser_cfg_angles(laser):
    return laser.angles_rad


@pytest.mark.parametrize("negate", [0, 1])
def test_raster_of_polygon_world_gives_same_ranges_within_one_cell(tmp_path, negate):
    poly = load_world("paper_corridor")
    occupied, origin = poly.occupancy_raster(RES)
    path = save_map(tmp_path, occupied, negate=negate, origin=(*origin.tolist(), 0.0),
                    start=poly.start.tolist())
    raster = load_world(path)
    rng = np.random.default_rng(0)
    laser_cfg = LaserConfig(range_noise_std_m=0.0, n_beams=361)
    laser_p = Laser(poly, laser_cfg, rng)
    laser_r = Laser(raster, laser_cfg, rng)
    for T in ([1.0, 0.8, 0.0], [11.2, 4.0, 1.5], [5.0, -1.5, 1.2], [8.0, 8.2, 3.0]):
        T = np.array(T)
        r_poly, r_rast = laser_p.true_ranges(T), laser_r.true_ranges(T)
        both_hit = (r_poly < 8.0) & (r_rast < 8.0)
        assert both_hit.mean() > 0.8
        # every beam end lies within one cell (diagonal) of the other world's walls; ranges
        # themselves differ more only at grazing incidence, where a one-cell shift of a wall
        # moves the hit far along the beam
        angles = laser_cfg_angles(laser_p) + T[2]
        for r, other in ((r_rast, poly), (r_poly, raster)):
            ends = T[:2] + r[both_hit, None] * np.column_stack([np.cos(angles), np.sin(angles)])[
                both_hit]
            assert other.clearance(ends).max() <= np.sqrt(2) * RES + 1e-9
        head_on = np.abs(r_poly - r_rast)[both_hit]
        assert np.median(head_on) <= RES


def test_cells_outside_image_are_walls_and_unknown_is_wall(tmp_path):
    occupied = np.zeros((40, 60), dtype=bool)  # all free: the image edge is the only wall
    path = save_map(tmp_path, occupied, origin=(1.0, 2.0, 0.0))
    world = load_world(path)
    assert world.bounds == pytest.approx((1.0, 2.0, 4.0, 4.0))
    r = Laser(world, LaserConfig(range_noise_std_m=0.0), np.random.default_rng(0)).true_ranges(
        np.array([2.0, 3.0, 0.0]))
    assert r[90] == pytest.approx(2.0, abs=1e-9)  # straight ahead to x = 4
    img = np.full((20, 20), 205, dtype=np.uint8)  # unknown grey: p = 0.196.. between thresholds
    img[5:15, 5:15] = 254
    Image.fromarray(img).save(tmp_path / "u.pgm")
    (tmp_path / "u.yaml").write_text(yaml.safe_dump(
        {"image": "u.pgm", "resolution": 0.1, "origin": [0, 0, 0]}))
    assert load_world(tmp_path / "u.yaml").free_region.area == pytest.approx(1.0)


def test_coarser_raster_keeps_one_pixel_walls():
    world = load_world("apartment")
    native, _ = world.occupancy_raster(RES)
    coarse, _ = world.occupancy_raster(0.2)
    assert coarse.shape == (int(np.ceil(native.shape[0] / 4)), int(np.ceil(native.shape[1] / 4)))
    # every occupied native pixel lies in an occupied coarse cell (the any-pixel rule)
    ii, jj = np.nonzero(native)
    assert coarse[ii // 4, jj // 4].all()


def test_bad_raster_values(tmp_path):
    occupied = np.zeros((10, 10), dtype=bool)
    path = save_map(tmp_path, occupied)
    doc = yaml.safe_load(path.read_text())
    for key, value, problem in [("free_thresh", 0.9, "below"), ("negate", 3, "negate"),
                                ("origin", [0, 0], "origin"), ("occupied_thresh", 2, "[0, 1]")]:
        path.write_text(yaml.safe_dump({**doc, key: value}))
        with pytest.raises(WorldError, match="map.yaml") as err:
            load_world(path)
        assert problem in str(err.value)
    (tmp_path / "map.pgm").write_text("not an image")
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(WorldError, match="cannot read image"):
        load_world(path)


@pytest.mark.parametrize(("resolution", "message"), [
    ("1.0e+300", r"spans 2e\+300 m"), ("9.5e+153", r"beyond 100000 m"),
    ("1.0e-300", r"below 0.0001 m")])
def test_a_resolution_that_overflows_or_underflows_the_map_is_a_world_error(
        tmp_path, resolution, message):
    """Found by fuzzing: a huge resolution crashed GEOS (non-noded intersection, NaN)."""
    from PIL import Image

    from gnt_slam.errors import WorldError
    from gnt_slam.world import load_world

    Image.fromarray(np.full((2, 2), 254, dtype=np.uint8)).save(tmp_path / "m.png")
    (tmp_path / "w.yaml").write_text(f"image: m.png\nresolution: {resolution}\n"
                                     "origin: [0.0, 0.0, 0.0]\n")
    with pytest.raises(WorldError, match=message):
        load_world(tmp_path / "w.yaml")
