"""Fuzzing the input boundary (issue 14): malformed worlds (polygon YAML, map_server YAML +
PGM/PNG), configs, CARMEN logs, TUM, g2o and map_server files, and command lines end in a
GntSlamError of one line naming the file (or a one-line usage message and a non-zero exit),
within a time and memory bound; anything else is a crash. Seeded (the derandomised profile of
tests/conftest.py), modest example counts; benchmarks/fuzz_counts.py prints the counts."""

import pytest
from hypothesis import HealthCheck, given, settings

from gnt_slam.testing import fuzz_inputs as inputs
from gnt_slam.testing.fuzz_targets import run_cli, run_target

FUZZ = settings(max_examples=100, suppress_health_check=[HealthCheck.too_slow])
STRATEGIES = {
    "world_yaml": inputs.WORLD_YAML, "raster_world": inputs.RASTER_WORLD,
    "config_yaml": inputs.CONFIG_YAML, "carmen_log": inputs.CARMEN_LOG,
    "tum": inputs.TUM_TEXT, "g2o": inputs.G2O_FILE, "map_server": inputs.RASTER_WORLD,
}


@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_file_loaders_fail_only_with_one_line_errors_naming_the_file(name):
    @FUZZ
    @given(STRATEGIES[name])
    def fuzz(value):
        run_target(name, value)

    fuzz()


@FUZZ
@given(inputs.bad_argv())
def test_bad_command_lines_are_one_line_and_non_zero(argv):
    run_cli(argv)


def test_a_file_name_with_line_breaks_is_still_a_one_line_error():
    """Found by the command-line fuzzer: a carriage return or NEL in a path split the one
    error line in two; control characters are now escaped."""
    assert run_cli(["slam", "--log", "@a\r\x85b.clf"]) == "GntSlamError"
    assert run_cli(["explore", "--world", "w\n.yaml"]) == "GntSlamError"
