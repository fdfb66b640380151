"""The CLI's error boundary, as a user meets it: every command, through a real subprocess.

A usage error (unknown option, bad or missing value, unknown command) is one line on stderr
naming the command, with a non-zero exit and no traceback; the same holds for GntSlamError.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
USAGE_EXIT = 2

# (argv, the command that must be named, a fragment of the message)
USAGE_ERRORS = [
    (["explore", "--wrold", "office"], "gnt-slam explore", "No such option: --wrold"),
    (["explore", "--world", "office", "--seed", "abc"], "gnt-slam explore", "'--seed'"),
    (["explore", "--world", "office", "--max-steps", "1.5"], "gnt-slam explore", "'--max-steps'"),
    (["explore"], "gnt-slam explore", "Missing option '--world'"),
    (["explore", "--world"], "gnt-slam", "'--world' requires an argument"),
    (["benchmark", "--worlds", "office", "--out", "b", "--sedes", "0"], "gnt-slam benchmark",
     "No such option: --sedes"),
    (["benchmark", "--worlds", "office", "--out", "b", "--workers", "x"], "gnt-slam benchmark",
     "'--workers'"),
    (["benchmark", "--worlds", "office", "--out", "b", "--connect-timeout", "soon"],
     "gnt-slam benchmark", "'--connect-timeout'"),
    (["benchmark", "--worlds", "office"], "gnt-slam benchmark", "Missing option '--out'"),
    (["slam", "--lgo", "x.clf"], "gnt-slam slam", "No such option: --lgo"),
    (["slam", "--log", "x.clf", "--max-scans", "many"], "gnt-slam slam", "'--max-scans'"),
    (["slam", "--out", "s"], "gnt-slam slam", "give exactly one of --log FILE or --bag PATH"),
    (["slam", "--log", "x.clf", "--bag", "x.bag"], "gnt-slam slam", "exactly one of"),
    (["worlds", "--rendr", "x"], "gnt-slam worlds", "No such option: --rendr"),
    (["worlds", "extra"], "gnt-slam worlds", "unexpected extra argument"),
    (["explroe", "--world", "office"], "gnt-slam", "No such command 'explroe'"),
]

# bad values the library rejects: GntSlamError, one line, exit 2
LIBRARY_ERRORS = [
    (["explore", "--world", "no_such_world", "--max-steps", "1"], "unknown world"),
    (["explore", "--world", "office", "--strategy", "random", "--max-steps", "1"], "strategy"),
    (["benchmark", "--worlds", "office", "--seeds", "4-2", "--out", "{tmp}/b"], "--seeds"),
    (["benchmark", "--worlds", "office", "--workers", "0", "--out", "{tmp}/b"], "--workers"),
    (["slam", "--log", "{tmp}/missing.clf", "--out", "{tmp}/s"], "missing.clf"),
    (["slam", "--bag", "{tmp}/missing.bag", "--out", "{tmp}/s"], "missing.bag: no such bag"),
]


def gnt_slam(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p))
    return subprocess.run([sys.executable, "-m", "gnt_slam.cli", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=120)


def one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


@pytest.mark.parametrize(("args", "command", "fragment"), USAGE_ERRORS,
                         ids=[" ".join(a) for a, _, _ in USAGE_ERRORS])
def test_usage_errors_are_one_line_and_exit_2(args, command, fragment, tmp_path):
    result = gnt_slam(args, tmp_path)
    assert result.returncode == USAGE_EXIT, result.stderr
    line = one_line(result.stderr)
    assert line.startswith(f"{command}: error: ") and fragment in line, line
    assert result.stdout == ""
    assert list(tmp_path.iterdir()) == []  # nothing ran


@pytest.mark.parametrize(("args", "fragment"), LIBRARY_ERRORS,
                         ids=[" ".join(a) for a, _ in LIBRARY_ERRORS])
def test_library_errors_are_one_line_and_exit_2(args, fragment, tmp_path):
    result = gnt_slam([a.format(tmp=tmp_path) for a in args], tmp_path)
    assert result.returncode == 2, result.stderr
    line = one_line(result.stderr)
    assert line.startswith("gnt-slam: error: ") and fragment in line, line


@pytest.mark.parametrize("command", ["worlds", "explore", "benchmark", "slam"])
def test_every_command_has_help_printed_as_written(command, tmp_path):
    """Help texts are plain text: a bracket in one ("[/odom if present, else /tf]") once
    crashed `slam --help` in rich's markup parser, and "[config: gnt]" was swallowed."""
    result = gnt_slam([command, "--help"], tmp_path)
    assert result.returncode == 0 and "Traceback" not in result.stderr, result.stderr
    assert "--help" in result.stdout
    if command == "explore":
        assert "[config: gnt]" in result.stdout
    if command == "slam":
        assert "[/odom if present" in result.stdout
    if command == "benchmark":  # every ablation is named (the help wraps lines, even at "-")
        from gnt_slam.eval.benchmark import ABLATIONS
        text = "".join(result.stdout.split())
        assert all(a in text for a in ABLATIONS), text


def test_help_exits_0_and_bare_command_shows_help(tmp_path):
    result = gnt_slam(["explore", "--help"], tmp_path)
    assert result.returncode == 0 and "--world" in result.stdout and result.stderr == ""
    bare = gnt_slam([], tmp_path)
    assert bare.returncode != 0 and "Commands" in bare.stdout + bare.stderr
    assert "Traceback" not in bare.stderr
