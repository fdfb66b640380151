"""Property tests: random YAML fragments only ever raise WorldError from the loader."""

import contextlib

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gnt_slam.errors import WorldError
from gnt_slam.world import load_world, world_from_dict

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10, 10),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5))
points = st.lists(st.one_of(st.floats(-5, 5), st.integers(-5, 5), scalars), min_size=0, max_size=3)
rings = st.lists(points, max_size=7)
values = st.one_of(scalars, points, rings, st.lists(rings, max_size=3))
keys = st.sampled_from(["boundary", "obstacles", "start", "name", "description", "image",
                        "resolution", "origin", "negate", "free_thresh", "occupied_thresh",
                        "mode", "extra"])
FIXTURE_OK = [HealthCheck.function_scoped_fixture]  # tmp_path is only overwritten
documents = st.one_of(values, st.dictionaries(keys, values, max_size=5))


@settings(max_examples=300, deadline=None)
@given(documents)
def test_random_documents_only_raise_world_error(doc):
    with contextlib.suppress(WorldError):
        world_from_dict(doc)


@settings(max_examples=100, deadline=None, suppress_health_check=FIXTURE_OK)
@given(st.text(max_size=80))
def test_random_yaml_text_only_raises_world_error(tmp_path, text):
    path = tmp_path / "w.yaml"
    path.write_text(text)
    with contextlib.suppress(WorldError):
        load_world(path)


@settings(max_examples=100, deadline=None, suppress_health_check=FIXTURE_OK)
@given(st.dictionaries(keys, values, max_size=5))
def test_random_documents_through_yaml(tmp_path, doc):
    path = tmp_path / "w.yaml"
    try:
        path.write_text(yaml.safe_dump(doc))
    except (ValueError, yaml.YAMLError):
        return
    with contextlib.suppress(WorldError):
        load_world(path)
