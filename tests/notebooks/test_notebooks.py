"""Execute every notebook top to bottom with nbclient; any cell that raises fails the test.

Notebooks run with the notebooks folder as working directory (as in Jupyter), with their own
small default configurations. ``real_log`` also runs with the log pointed at a missing file, to
check that it then says so and skips its work instead of raising.
"""

from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS_DIR = Path(__file__).resolve().parents[2] / "notebooks"
CELL_TIMEOUT_S = 300
KERNEL_NAME = "python3"
NOTEBOOKS = ["pose_graph", "gap_tracking", "real_log"]


def execute(name: str):
    nb = nbformat.read(NOTEBOOKS_DIR / f"{name}.ipynb", as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=CELL_TIMEOUT_S, kernel_name=KERNEL_NAME,
        resources={"metadata": {"path": str(NOTEBOOKS_DIR)}},
    )
    client.execute()  # raises CellExecutionError if a cell raises
    return nb


def stream_text(nb) -> str:
    return "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                   for o in c.get("outputs", []) if o.get("output_type") == "stream")


def figure_count(nb) -> int:
    return sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code"
               for o in c.get("outputs", []))


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_is_committed_without_outputs(name):
    nb = nbformat.read(NOTEBOOKS_DIR / f"{name}.ipynb", as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, f"{name} has no code cells"
    assert all(not c.outputs and c.execution_count is None for c in code), (
        f"{name}.ipynb is committed with outputs; clear them before committing")


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs(name, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")  # the notebooks switch to inline themselves
    nb = execute(name)
    if name == "real_log" and "log not found" in stream_text(nb):
        return  # ran, and skipped its work with a message (the log is optional)
    assert figure_count(nb) >= 1, f"{name} drew no figure"


@pytest.mark.slow
def test_real_log_notebook_skips_without_the_log(monkeypatch, tmp_path):
    monkeypatch.setenv("GNT_SLAM_CARMEN_LOG", str(tmp_path / "absent.clf"))
    nb = execute("real_log")
    assert "log not found" in stream_text(nb)
    assert figure_count(nb) == 0
