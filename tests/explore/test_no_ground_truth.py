"""The robot-side code reads no ground truth: no module of slam, gaps, gnt, planning or the
strategies may import gnt_slam.world or gnt_slam.sim, directly or through another module; and
the robot's outputs, in its own frame (relative to its start), do not change when the world
and its start are moved by a rigid transform."""

import ast
import importlib
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from gnt_slam.config import GntSlamConfig
from gnt_slam.explore.mission import Mission
from gnt_slam.geometry import compose, inverse, transform_points, wrap_angle
from gnt_slam.world import world_from_dict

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


# --- the robot's outputs do not depend on where the world is ------------------------------

def moved_world_doc(T_new_old: np.ndarray) -> dict:
    """paper_corridor moved by the rigid transform T_new_old (boundary and start pose)."""
    doc = yaml.safe_load((PKG.parent / "worlds" / "paper_corridor.yaml").read_text())
    boundary = transform_points(T_new_old, np.array(doc["boundary"], dtype=float))
    start = compose(T_new_old, np.array(doc["start"], dtype=float))
    return {**doc, "name": "moved", "boundary": boundary.tolist(), "start": start.tolist()}


def run_in(doc: dict, mapping: str, max_steps: int) -> Mission:
    config = GntSlamConfig()
    config.explore.mapping = mapping
    mission = Mission(world_from_dict(doc), config)
    mission.run(max_steps)
    return mission


def own_frame(mission: Mission, attr: str) -> np.ndarray:
    """A recorded pose track relative to the start: the robot's own frame."""
    T_start = inverse(mission.world.start)
    return np.array([compose(T_start, T) for T in mission.recorder.array(attr)])


def gaps_own_frame(mission: Mission) -> np.ndarray:
    xy = np.array([g.mean_xy for g in mission.gap_result.gaps])
    return transform_points(inverse(mission.world.start), xy)


def assert_same_run(a: Mission, b: Mission, tol: float, gap_tol_m: float | None = None) -> None:
    assert a.state.step == b.state.step and a.state.terminated == b.state.terminated
    for attr in ("T_odom_robot", "T_map_robot"):
        diff = own_frame(a, attr) - own_frame(b, attr)
        diff[:, 2] = wrap_angle(diff[:, 2])
        assert np.abs(diff).max() < tol, attr
    assert [g.side for g in a.gap_result.gaps] == [g.side for g in b.gap_result.gaps]
    np.testing.assert_allclose(gaps_own_frame(a), gaps_own_frame(b), atol=gap_tol_m or tol)


def test_slam_and_gaps_are_blind_to_a_rigid_motion_of_the_world():
    """The world and its start turned by 0.7 rad and moved by (13.3, -4.2) m: over the first
    look around (fixed commands), the odometry, the SLAM estimate and the gaps, all relative to
    the start, are those of the original world; the gaps' tangent points to within one voxel
    of the point map (its voxel lattice is fixed in the map frame, which turned with the
    world). Ground truth read on the robot side (world coordinates) would show here."""
    spin_steps = 27  # ceil(2 pi / (max_omega 1.2 rad/s * dt 0.2 s)): the look around
    moved = moved_world_doc(np.array([13.3, -4.2, 0.7]))
    home = moved_world_doc(np.zeros(3))
    a, b = run_in(home, "slam", spin_steps), run_in(moved, "slam", spin_steps)
    assert len(a.gap_result.gaps) >= 3 and len(a.mapper.keyframes) >= 3
    assert_same_run(a, b, tol=1e-6, gap_tol_m=GntSlamConfig().slam.front_end.voxel_size_m)


def test_the_run_is_blind_to_a_translation_on_the_planning_lattice():
    """Moved by (20, -7) m, a whole number of planning cells (0.1 m) and coverage cells: every
    step of an exploration (ground-truth poses: no ICP threads) is the same in the robot's own
    frame, to rounding. 115 steps: the look around, gap chases and frontier goals along the
    corridor. Rounding is not nothing: a map point on a voxel boundary lands in the other voxel
    when the world moves (x / 0.05 and (x + 20) / 0.05 - 400 differ in the last bit), and a gap
    built on it moves by 1e-5 m; over a whole run such a flip eventually changes a decision
    (here at step 119, where the two robots, driving to the same frontier goal, take the two
    sides of a tie in the planner), which says nothing about what the robot reads."""
    a = run_in(moved_world_doc(np.zeros(3)), "ground-truth", 115)
    b = run_in(moved_world_doc(np.array([20.0, -7.0, 0.0])), "ground-truth", 115)
    assert a.state.step == 115 and a.coverage.coverage > 0.6  # the corridor explored
    assert_same_run(a, b, tol=1e-9)
    # the evaluation side rasterises the world's polygon: cells on its edges flip the same
    # way (7e-4 of the area at step 200); the robot's side above is exact
    assert a.coverage.coverage == pytest.approx(b.coverage.coverage, abs=2e-3)


@pytest.mark.xfail(strict=True, reason=(
    "the robot's map frame is the world frame (its odometry starts at the true start pose), "
    "so its planning lattice sits at the world's origin: half a cell of world offset changes "
    "its grid and, after the look around, its path"))
def test_the_whole_run_is_blind_to_half_a_planning_cell_of_offset():
    a = run_in(moved_world_doc(np.zeros(3)), "ground-truth", 120)
    b = run_in(moved_world_doc(np.array([0.05, 0.0, 0.0])), "ground-truth", 120)
    assert_same_run(a, b, tol=1e-6)
