"""A floor-plan image the project has never seen (drawn here, one- to two-pixel walls) goes
through the map_server loader and the whole GNT + SLAM loop to complete coverage."""

import pytest
from PIL import Image, ImageDraw

from gnt_slam.config import GntSlamConfig
from gnt_slam.explore.mission import Mission
from gnt_slam.world import load_world

RES_M = 0.05


def draw_plan(path, size_m, walls_m, doors_m):
    w_px, h_px = int(size_m[0] / RES_M), int(size_m[1] / RES_M)
    img = Image.new("L", (w_px, h_px), 254)
    draw = ImageDraw.Draw(img)

    def px(x, y):
        return x / RES_M, h_px - y / RES_M

    for x0, y0, x1, y1 in walls_m:
        draw.line([px(x0, y0), px(x1, y1)], fill=0, width=2)
    for x0, y0, x1, y1 in doors_m:
        draw.line([px(x0, y0), px(x1, y1)], fill=254, width=4)
    img.save(path.with_suffix(".pgm"))
    path.write_text(
        f"image: {path.stem}.pgm\nresolution: {RES_M}\norigin: [0.0, 0.0, 0.0]\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\nstart: [1.0, 1.2, 0.0]\n"
    )
    return path


@pytest.mark.slow
def test_unseen_floor_plan_image_is_explored(tmp_path):
    W, H = 10.0, 7.0
    outer = [(0.1, 0.1, W - 0.1, 0.1), (W - 0.1, 0.1, W - 0.1, H - 0.1),
             (W - 0.1, H - 0.1, 0.1, H - 0.1), (0.1, H - 0.1, 0.1, 0.1)]
    inner = [(0.1, 2.6, W - 0.1, 2.6), (5.0, 2.6, 5.0, H - 0.1)]  # hall below two rooms
    doors = [(1.8, 2.6, 2.9, 2.6), (6.6, 2.6, 7.7, 2.6)]
    world = load_world(draw_plan(tmp_path / "plan.yaml", (W, H), outer + inner, doors))
    assert world.raster is not None
    mission = Mission(world, GntSlamConfig())
    assert mission.run(1500) == "complete"
    assert mission.coverage.coverage >= 0.95
    assert mission.sim.collisions == 0
