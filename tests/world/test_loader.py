"""Polygon world loading: built-ins, validation errors naming file and problem, the CLI."""

import numpy as np
import pytest
import yaml

from gnt_slam.cli import main
from gnt_slam.errors import WorldError
from gnt_slam.world import load_world, registry
from gnt_slam.world.registry import builtin_worlds

BUILTINS = ["paper_corridor", "office", "loop", "rooms", "maze", "cave", "apartment"]
SQUARE = [[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]]


def write(tmp_path, doc, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_world_loads_with_free_start(name):
    world = load_world(name)
    assert world.name == name
    assert world.description
    assert world.is_free(world.start[None, :2], clearance_m=0.3)[0]
    width_m, height_m = world.size_m
    assert 10.0 <= max(width_m, height_m) <= 30.0
    assert world.segments_xy.shape[1] == 4 and len(world.segments_xy) >= 4
    assert world.free_region.geom_type == "Polygon"  # one connected free space


def test_registry_lists_every_builtin():
    infos = {i.name: i for i in builtin_worlds()}
    assert set(BUILTINS) <= set(infos)
    assert infos["office"].size_text == "24.0 x 13.6 m"


def test_load_by_path_equals_load_by_name():
    by_name = load_world("rooms")
    by_path = load_world(by_name.path)
    np.testing.assert_array_equal(by_name.segments_xy, by_path.segments_xy)


@pytest.mark.parametrize(
    ("doc", "problem"),
    [
        ({"boundary": [[0, 0], [4, 4], [4, 0], [0, 4], [0, 0]]}, "self-intersecting"),
        ({"boundary": [[0, 0], [4, 0], [4, 4], [0, 4]]}, "open"),
        ({"boundary": [[0, 0], [4, 0], [0, 0]]}, "at least 3"),
        ({"boundary": SQUARE, "start": [4.5, 2.0, 0.0]}, "start"),
        ({"boundary": SQUARE, "obstacles": [[[1, 1], [3, 1], [3, 3], [1, 3], [1, 1]]],
          "start": [2.0, 2.0, 0.0]}, "inside a wall"),
        ({"boundary": SQUARE, "colour": "red"}, "unknown key"),
        ({"boundary": SQUARE, "start": [1, 1]}, "start"),
        ({"boundary": [[0, 0], [4, "a"], [4, 4], [0, 0]]}, "numbers"),
        ({"obstacles": []}, "missing 'boundary'"),
        ({"boundary": SQUARE, "obstacles": [[[-1, -1], [5, -1], [5, 5], [-1, 5], [-1, -1]]]},
         "no free space"),
        ({"image": "missing.pgm", "resolution": 0.05, "origin": [0, 0, 0]}, "not found"),
        ({"image": "x.pgm", "resolution": -0.05, "origin": [0, 0, 0]}, "resolution"),
        ("boundary: [[0, 0], [1, 0]\n", "YAML"),
        ("- just\n- a list\n", "mapping"),
    ],
)
def test_bad_world_file_names_file_and_problem(tmp_path, doc, problem):
    path = write(tmp_path, doc)
    with pytest.raises(WorldError) as err:
        load_world(path)
    assert str(path) in str(err.value)
    assert problem in str(err.value)


def test_unknown_name_lists_builtins():
    with pytest.raises(WorldError, match="office"):
        load_world("no_such_world")
    with pytest.raises(WorldError, match="not found"):
        load_world("no/such/world.yaml")


def test_missing_start_gets_the_most_clear_point(tmp_path):
    world = load_world(write(tmp_path, {"boundary": SQUARE}, "ok.yaml"))
    np.testing.assert_allclose(world.start[:2], [2.0, 2.0], atol=0.1)


def test_cli_lists_worlds(capsys):
    assert main(["worlds"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in BUILTINS)


def test_cli_renders_pngs(tmp_path, capsys):
    assert main(["worlds", "--render", str(tmp_path)]) == 0
    pngs = sorted(p.stem for p in tmp_path.glob("*.png"))
    assert set(BUILTINS) <= set(pngs)
    assert all(p.stat().st_size > 5000 for p in tmp_path.glob("*.png"))


def test_cli_bad_world_prints_one_line_and_exits_2(tmp_path, monkeypatch, capsys):
    write(tmp_path, {"boundary": [[0, 0], [4, 0], [4, 4], [0, 4]]}, "broken.yaml")
    monkeypatch.setattr(registry, "WORLDS_DIR", tmp_path)
    assert main(["worlds"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "broken.yaml" in err and "open" in err
