"""Nothing lost (issue 14): ``kill -9`` of ``gnt-slam explore`` leaves no folder that looks
finished. The run folder is written into a hidden temporary sibling and renamed into place
when complete (gnt_slam/io/run_folder.py): a kill during the run leaves no folder, a kill
while the folder is being written leaves the previous finished run untouched."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def start_explore(out: Path, max_steps: int, world: str = "paper_corridor") -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p))
    cmd = [sys.executable, "-m", "gnt_slam.cli", "explore", "--world", world,
           "--max-steps", str(max_steps), "--gif", "--out", str(out)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def kill_when(proc: subprocess.Popen, ready, timeout_s: float = 300.0) -> None:
    """SIGKILL the process group as soon as ready() holds."""
    deadline = time.monotonic() + timeout_s
    while not ready():
        assert proc.poll() is None, "explore ended before it could be killed"
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.002)
    os.killpg(proc.pid, signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL


def visible_folders(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if not p.name.startswith("."))


@pytest.mark.slow
def test_kill_during_the_run_leaves_no_run_folder(tmp_path):
    out = tmp_path / "run"
    proc = start_explore(out, max_steps=5000, world="office")  # a run of 20 s and more
    started = time.monotonic()
    kill_when(proc, lambda: time.monotonic() - started > 8.0)  # well into the run
    assert visible_folders(tmp_path) == []


@pytest.mark.slow
def test_kill_while_the_folder_is_written_keeps_the_previous_finished_run(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "metrics.json").write_text(json.dumps({"terminated": "complete", "old": True}))
    proc = start_explore(out, max_steps=40)
    kill_when(proc, lambda: any(p.name.startswith(".run.tmp-") for p in tmp_path.iterdir()))
    assert visible_folders(tmp_path) == ["run"]
    assert json.loads((out / "metrics.json").read_text())["old"] is True
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]  # not half replaced
