"""Shared pytest settings."""

import os

import matplotlib
from hypothesis import settings

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

# Tests run in-process and in parallel: keep every core (pinning is for repeatable CLI runs;
# test_explore_cli.py checks it in subprocesses of their own).
os.environ.setdefault("GNT_SLAM_ALL_CORES", "1")

# Hypothesis draws the same examples on every run (seeded from each test's own hash) and keeps
# no example database, so a test passes or fails the same way everywhere; loaded before any
# test module, so each test's own @settings(...) inherits it. HYPOTHESIS_PROFILE=explore
# searches afresh (random seeds, more examples) when hunting for new failures.
settings.register_profile("gnt_slam", derandomize=True, database=None, deadline=None,
                          print_blob=True)
settings.register_profile("explore", derandomize=False, database=None, deadline=None,
                          max_examples=1000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "gnt_slam"))
