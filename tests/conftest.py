"""Shared pytest settings."""

import os

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

# Tests run in-process and in parallel: keep every core (pinning is for repeatable CLI runs;
# test_explore_cli.py checks it in subprocesses of their own).
os.environ.setdefault("GNT_SLAM_ALL_CORES", "1")
