"""A rerun recording of a run (``--rrd FILE`` writes it, ``--viewer`` streams it to a spawned
viewer); made only through gnt_slam/viz/live.py, the one place that imports this module.

Entity paths (2D, map frame [m]; ``map`` carries a static y-flip so that rerun's 2D view, +y
down, draws the map the usual way up):

- ``map/points``: the point map; ``map/trajectory/{true,estimated,odometry}``: line strips
  (estimated = the keyframes' current SLAM estimates, so loop closures show as the strip
  moving); the three heavy ones every ``map_every_steps``;
- ``map/robot/{true,estimated,odometry}``: the pose of this step (every step);
- ``map/grid``: the occupancy grid (map_server grey levels), a pixel -> metre transform with
  the image at ``map/grid/image``, every ``grid_every_steps``;
- ``map/gaps``: tracked gaps' tangent points labelled ``<id><side>``, blue L / red R;
  ``map/gaps/ellipses``: their 95 % covariance ellipses (semi-axes sqrt(chi2.ppf(0.95, 2)
  lambda_i), as gnt_slam/viz/gaps.py draws them); ``map/goal``: the goal chased now;
- ``tree``: the Gap Navigation Tree as a directed graph (``GraphNodes`` / ``GraphEdges``,
  labels ``<gap id><side>``, primitive leaves grey), every ``tree_every_steps``;
- ``metrics/coverage``, ``metrics/step_ms`` (explore), ``metrics/keyframes``,
  ``metrics/loop_closures`` (log SLAM): scalars.

Timelines: ``step`` (sequence) and ``sim_time`` (duration) for explore; ``scan`` (sequence) and
``scan_stamp`` (timestamp: the scan's stamp) for a log, where ``map/scan`` is the current scan
in the map frame. (rerun adds its own ``log_time``, the wall clock.)
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from gnt_slam.config import RerunConfig
from gnt_slam.gaps.types import Side
from gnt_slam.geometry import transform_points
from gnt_slam.viz.gaps import ELLIPSE_SCALE

log = logging.getLogger(__name__)

# colours (RGB) and sizes of what the recording shows
TRUE_COLOUR, EST_COLOUR, ODOM_COLOUR = (40, 160, 40), (30, 100, 220), (230, 120, 20)
MAP_COLOUR, SCAN_COLOUR, GOAL_COLOUR = (90, 90, 90), (200, 40, 200), (230, 30, 30)
SIDE_COLOURS = {Side.L: (31, 119, 180), Side.R: (214, 39, 40)}
PRIMITIVE_COLOUR = (160, 160, 160)
POINT_RADIUS_M, ROBOT_RADIUS_M, GOAL_RADIUS_M = 0.03, 0.15, 0.2
ELLIPSE_VERTICES = 33  # closed polyline, first == last
# map_server grey levels of unknown / free / occupied cells (ROS map_saver's)
GRID_GREY = {-1: 205, 0: 254, 100: 0}
Y_FLIP = np.diag([1.0, -1.0, 1.0])  # rerun's 2D views draw +y down


def ellipse_polyline(mean_xy: np.ndarray, cov: np.ndarray,
                     n: int = ELLIPSE_VERTICES) -> np.ndarray:
    """(n, 2) closed polyline of the 95 % ellipse of N(mean, cov): x = m + V sqrt(s^2 Lambda) u,
    u on the unit circle, s^2 = chi2.ppf(0.95, 2)."""
    lam, V = np.linalg.eigh(np.asarray(cov, dtype=float))
    a = np.linspace(0.0, 2.0 * np.pi, n)
    unit = np.column_stack([np.cos(a), np.sin(a)])
    return mean_xy + (unit * ELLIPSE_SCALE * np.sqrt(np.maximum(lam, 0.0))) @ V.T


def grid_image(occupancy: np.ndarray) -> np.ndarray:
    """uint8 grey image of a map_server occupancy array (-1 / 0 / 100, row 0 = max y)."""
    grey = np.full(occupancy.shape, GRID_GREY[-1], dtype=np.uint8)
    grey[occupancy == 0] = GRID_GREY[0]
    grey[occupancy >= 50] = GRID_GREY[100]
    return grey


def _blueprint(with_tree: bool) -> rrb.Blueprint:
    views = [rrb.Spatial2DView(origin="/", contents=["/map/**"], name="map")]
    side = [rrb.TimeSeriesView(origin="/metrics", name="metrics")]
    if with_tree:
        side.insert(0, rrb.GraphView(origin="/tree", name="gap navigation tree"))
    return rrb.Blueprint(rrb.Horizontal(*views, rrb.Vertical(*side), column_shares=[3, 2]))


class RerunView:
    """The LiveView (gnt_slam/viz/live.py) that logs to rerun."""

    def __init__(self, config: RerunConfig, rrd_path: Path | None = None,
                 spawn_viewer: bool = False, name: str = "gnt_slam"):
        self.config = config
        self.rec = rr.RecordingStream("gnt_slam")
        self.rec.send_recording_name(name)
        if spawn_viewer:
            self.rec.spawn(connect=rrd_path is None)
        if rrd_path is not None:
            Path(rrd_path).parent.mkdir(parents=True, exist_ok=True)
            sinks = [rr.FileSink(str(rrd_path))] + ([rr.GrpcSink()] if spawn_viewer else [])
            self.rec.set_sinks(*sinks)
        self._blueprint_sent = False
        self._last_tree: dict | None = None
        self.rec.log("map", rr.Transform3D(mat3x3=Y_FLIP), static=True)

    def _send_blueprint(self, with_tree: bool) -> None:
        if not self._blueprint_sent:
            self.rec.send_blueprint(_blueprint(with_tree))
            self._blueprint_sent = True

    # --- shared entities ---------------------------------------------------------------
    def _points(self, path: str, xy: np.ndarray, colour, radius: float = POINT_RADIUS_M,
                labels: list[str] | None = None) -> None:
        self.rec.log(path, rr.Points2D(np.asarray(xy, float).reshape(-1, 2), colors=colour,
                                       radii=radius, labels=labels))

    def _strip(self, path: str, xy: np.ndarray, colour) -> None:
        self.rec.log(path, rr.LineStrips2D([np.asarray(xy, float).reshape(-1, 2)],
                                           colors=colour))

    def _grid(self, grid) -> None:
        occupancy, resolution_m, origin_xy = grid.to_map_server()
        height = occupancy.shape[0]
        # pixel (u, v), row 0 = max y: x = ox + u res, y = oy + (H - v) res
        pixel_to_map = np.diag([resolution_m, -resolution_m, 1.0])
        self.rec.log("map/grid", rr.Transform3D(
            translation=[origin_xy[0], origin_xy[1] + height * resolution_m, 0.0],
            mat3x3=pixel_to_map))
        self.rec.log("map/grid/image", rr.Image(grid_image(occupancy), color_model="L",
                                                draw_order=-10.0))

    # --- explore -------------------------------------------------------------------------
    def log_mission_step(self, mission) -> None:
        step = mission.recorder.steps[-1]
        k, cfg = step.step, self.config
        tree = getattr(mission.strategy, "tree", None)
        self._send_blueprint(tree is not None)
        self.rec.set_time("step", sequence=k)
        self.rec.set_time("sim_time", duration=step.t_s)
        for what, T, colour in (("true", step.T_world_robot, TRUE_COLOUR),
                                ("estimated", step.T_map_robot, EST_COLOUR),
                                ("odometry", step.T_odom_robot, ODOM_COLOUR)):
            self._points(f"map/robot/{what}", T[:2], colour, ROBOT_RADIUS_M)
        self._log_gaps(mission)
        self._log_goal(step.goal_xy, step.target)
        self.rec.log("metrics/coverage", rr.Scalars(step.coverage))
        step_ms = mission.state.timing_ms.get("step")
        if step_ms:
            self.rec.log("metrics/step_ms", rr.Scalars(step_ms[-1]))
        if k % cfg.map_every_steps == 0:
            self._log_trajectories(mission)
        if k % cfg.grid_every_steps == 0 and mission.grid is not None:
            self._grid(mission.grid)
        if tree is not None and k % cfg.tree_every_steps == 0:
            self._log_tree(tree, getattr(mission.strategy, "target", None))

    def _log_trajectories(self, mission) -> None:
        rec = mission.recorder
        self._points("map/points", mission.mapper.point_map.points_xy, MAP_COLOUR)
        self._strip("map/trajectory/true", rec.array("T_world_robot")[:, :2], TRUE_COLOUR)
        self._strip("map/trajectory/odometry", rec.array("T_odom_robot")[:, :2], ODOM_COLOUR)
        kf_xy = np.array([kf.T_map_robot[:2] for kf in mission.mapper.keyframes]).reshape(-1, 2)
        self._strip("map/trajectory/estimated", kf_xy, EST_COLOUR)

    def _log_gaps(self, mission) -> None:
        gaps = list(mission.gap_result.gaps) if mission.gap_result is not None else []
        xy = np.array([g.mean_xy for g in gaps]).reshape(-1, 2)
        colours = [SIDE_COLOURS[Side(g.side)] for g in gaps]
        self.rec.log("map/gaps", rr.Points2D(xy, colors=colours or None, radii=0.08,
                                             labels=[f"{g.id}{Side(g.side).value}"
                                                     for g in gaps]))
        self.rec.log("map/gaps/ellipses", rr.LineStrips2D(
            [ellipse_polyline(g.mean_xy, g.cov) for g in gaps], colors=colours or None))

    def _log_goal(self, goal_xy: np.ndarray | None, target: str) -> None:
        if goal_xy is None:
            self.rec.log("map/goal", rr.Clear(recursive=False))
        else:
            self._points("map/goal", goal_xy, GOAL_COLOUR, GOAL_RADIUS_M, labels=[target])

    def _log_tree(self, tree, chased: int | None) -> None:
        data = tree.to_node_link()
        if data == self._last_tree:
            return
        self._last_tree = data
        ids, labels, colours = [], [], []
        for node in data["nodes"]:
            ids.append(str(node["id"]))
            if node.get("gap_id") is None:
                labels.append(str(node["id"]))
                colours.append(MAP_COLOUR)
                continue
            labels.append(f"{node['gap_id']}{node['side']}" + ("*" if node["gap_id"] == chased
                                                              else ""))
            colours.append(PRIMITIVE_COLOUR if node["primitive"]
                           else SIDE_COLOURS[Side(node["side"])])
        edges = [(str(e["source"]), str(e["target"])) for e in data["edges"]]
        self.rec.log("tree", rr.GraphNodes(ids, labels=labels, colors=colours, show_labels=True))
        self.rec.log("tree", rr.GraphEdges(edges, graph_type="directed"))

    # --- log SLAM ------------------------------------------------------------------------
    def log_slam_scan(self, index: int, item, slam) -> None:
        self._send_blueprint(False)
        self.rec.set_time("scan", sequence=index)
        self.rec.set_time("scan_stamp", timestamp=item.scan.stamp_s)
        T_map_robot = slam.T_map_robot
        self._points("map/robot/estimated", T_map_robot[:2], EST_COLOUR, ROBOT_RADIUS_M)
        self._points("map/robot/odometry", item.T_odom_robot[:2], ODOM_COLOUR, ROBOT_RADIUS_M)
        self._points("map/scan", transform_points(T_map_robot, item.scan.points_robot_xy()),
                     SCAN_COLOUR)
        if index % self.config.map_every_scans == 0:
            self._log_slam_map(slam)

    def _log_slam_map(self, slam) -> None:
        self._points("map/points", slam.point_map.points_xy, MAP_COLOUR)
        kf_xy = np.array([kf.T_map_robot[:2] for kf in slam.keyframes]).reshape(-1, 2)
        self._strip("map/trajectory/estimated", kf_xy, EST_COLOUR)
        self.rec.log("metrics/keyframes", rr.Scalars(len(slam.keyframes)))
        self.rec.log("metrics/loop_closures", rr.Scalars(slam.stats.loop_closures_accepted))

    def log_slam_result(self, index, stamps_s, est_poses, odom_poses, slam, grid) -> None:
        self.rec.set_time("scan", sequence=index)
        self.rec.set_time("scan_stamp", timestamp=float(stamps_s[-1]))
        self._log_slam_map(slam)
        self._strip("map/trajectory/estimated", est_poses[:, :2], EST_COLOUR)
        self._strip("map/trajectory/odometry", odom_poses[:, :2], ODOM_COLOUR)
        if grid is not None:
            self._grid(grid)

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
