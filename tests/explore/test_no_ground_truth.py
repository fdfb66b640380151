"""The robot-side code reads no ground truth: no module of slam, gaps, gnt, planning or the
strategies may import gnt_slam.world or gnt_slam.sim, directly or through another module."""

import ast
import importlib
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[2] / "gnt_slam"
ROBOT_SIDE = ["slam", "gaps", "gnt", "planning"]
STRATEGIES = ["explore/base.py", "explore/gnt_strategy.py", "explore/frontier_strategy.py"]
FORBIDDEN = ("gnt_slam.world", "gnt_slam.sim")


def robot_side_files() -> list[Path]:
    files = [p for d in ROBOT_SIDE for p in sorted((PKG / d).rglob("*.py"))]
    return files + [PKG / s for s in STRATEGIES]


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    package = "gnt_slam." + ".".join(path.relative_to(PKG).with_suffix("").parts[:-1])
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                names.add(f"{base}.{node.module}" if node.module else base)
            elif node.module:
                names.add(node.module)
    return names


@pytest.mark.parametrize("path", robot_side_files(), ids=lambda p: str(p.relative_to(PKG)))
def test_robot_side_module_imports_no_ground_truth(path):
    bad = {m for m in imported_modules(path) if m.startswith(FORBIDDEN)}
    assert not bad, f"{path.relative_to(PKG)} imports ground truth: {sorted(bad)}"


def test_importing_robot_side_does_not_load_ground_truth():
    """Transitively too: importing every robot-side module in a fresh interpreter state must
    not pull in the world or the simulator."""
    import subprocess

    modules = [
        "gnt_slam." + ".".join(p.relative_to(PKG).with_suffix("").parts)
        for p in robot_side_files()
        if p.name != "__init__.py"
    ]
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        "bad = [m for m in sys.modules if m.startswith(('gnt_slam.world', 'gnt_slam.sim'))]\n"
        "assert not bad, bad\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]


def test_detector_works():
    """Guard against an empty robot-side list making the tests above vacuous."""
    assert len(robot_side_files()) >= 10
    assert importlib.util.find_spec("gnt_slam.gaps") is not None
