"""Fuzzing counts: run each fuzzer of tests/test_fuzz.py for N seeded inputs and print, per
format, the inputs tried and the outcomes by class (ok, each GntSlamError subclass, a usage
message; a crash or a broken contract is counted too, never hidden).

    .venv/bin/python benchmarks/fuzz_counts.py [--examples N]
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter

os.environ.setdefault("GNT_SLAM_ALL_CORES", "1")  # the CLI fuzzer runs main() in-process

from hypothesis import HealthCheck, given, settings  # noqa: E402

from gnt_slam.testing import fuzz_inputs as inputs  # noqa: E402
from gnt_slam.testing.fuzz_targets import run_cli, run_target  # noqa: E402

FORMATS = {
    "world_yaml": inputs.WORLD_YAML, "raster_world": inputs.RASTER_WORLD,
    "config_yaml": inputs.CONFIG_YAML, "carmen_log": inputs.CARMEN_LOG,
    "tum": inputs.TUM_TEXT, "g2o": inputs.G2O_FILE, "map_server": inputs.RASTER_WORLD,
    "command_line": inputs.bad_argv(),
}


def outcome(name: str, value) -> str:
    try:
        return run_cli(value) if name == "command_line" else run_target(name, value)
    except AssertionError as err:
        return f"CONTRACT ({str(err)[:60]})"
    except Exception as err:  # a crash: counted, shown in the table
        return f"CRASH {type(err).__name__}"


def count(name: str, n_examples: int) -> Counter:
    counts: Counter = Counter()

    @settings(max_examples=n_examples, derandomize=True, database=None, deadline=None,
              suppress_health_check=list(HealthCheck))
    @given(FORMATS[name])
    def fuzz(value):
        counts[outcome(name, value)] += 1

    fuzz()
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=100, help="inputs per format")
    args = parser.parse_args()
    print("| format | inputs | time [s] | outcomes by class |\n|---|---|---|---|")
    totals: Counter = Counter()
    for name in FORMATS:
        t0 = time.perf_counter()
        counts = count(name, args.examples)
        totals.update(counts)
        classes = ", ".join(f"{k} {v}" for k, v in counts.most_common())
        print(f"| {name} | {sum(counts.values())} | {time.perf_counter() - t0:.1f} | {classes} |")
    bad = {k: v for k, v in totals.items() if k.startswith(("CRASH", "CONTRACT"))}
    print(f"\n{sum(totals.values())} inputs, crashes or broken contracts: {bad or 'none'}")


if __name__ == "__main__":
    main()
