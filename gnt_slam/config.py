"""One typed configuration tree for every subsystem (pydantic), with YAML load/save.

Each component receives only its own section. Defaults and units live here, not in code.
Unknown keys are errors (a typo in a config file must not be silently ignored).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml
from pydantic import Field, ValidationError, model_validator

from gnt_slam.config_faults import (  # noqa: F401  (re-exported: one configuration tree)
    FAULT_PRESETS,
    EventFaultsConfig,
    FaultPreset,
    FaultsConfig,
    LaserFaultsConfig,
    OdometryFaultsConfig,
    fault_preset,
)
from gnt_slam.config_gnt import ChaseConfig, GntConfig  # noqa: F401  (re-exported)
from gnt_slam.config_planning import FrontierConfig, PlanningConfig  # noqa: F401  (re-exported)
from gnt_slam.config_section import Section as _Section
from gnt_slam.errors import ConfigError

# --- simulator (ground truth side) -------------------------------------------------------


class LaserConfig(_Section):
    """A SICK-type planar laser."""

    fov_rad: float = Field(math.pi, gt=0.0, le=2 * math.pi)
    n_beams: int = Field(181, ge=2)
    max_range_m: float = Field(8.0, gt=0.0)
    range_noise_std_m: float = Field(0.02, ge=0.0)
    dropout_prob: float = Field(0.0, ge=0.0, le=1.0)


class RobotConfig(_Section):
    """Unicycle robot: a disc with speed limits."""

    radius_m: float = Field(0.2, gt=0.0)
    max_speed_mps: float = Field(0.5, gt=0.0)
    max_omega_radps: float = Field(1.2, gt=0.0)


class OdometryNoiseConfig(_Section):
    """Four-alpha odometry noise (Thrun et al., Probabilistic Robotics, Table 5.6).

    Standard deviations: rot1/rot2 std = alpha1*|rot| + alpha2*trans,
    trans std = alpha3*trans + alpha4*(|rot1| + |rot2|).
    """

    alpha1: float = Field(0.05, ge=0.0)  # rotation noise from rotation [rad/rad]
    alpha2: float = Field(0.02, ge=0.0)  # rotation noise from translation [rad/m]
    alpha3: float = Field(0.05, ge=0.0)  # translation noise from translation [m/m]
    alpha4: float = Field(0.01, ge=0.0)  # translation noise from rotation [m/rad]


class SimConfig(_Section):
    dt_s: float = Field(0.2, gt=0.0)
    laser: LaserConfig = LaserConfig()
    robot: RobotConfig = RobotConfig()
    odometry: OdometryNoiseConfig = OdometryNoiseConfig()
    faults: FaultsConfig = FaultsConfig()

    @model_validator(mode="after")
    def _time_offset_within_a_step(self) -> SimConfig:
        if self.faults.laser.time_offset_s >= self.dt_s:
            raise ValueError(f"faults.laser.time_offset_s ({self.faults.laser.time_offset_s}) "
                             f"must be less than dt_s ({self.dt_s})")
        return self


# --- robot side ----------------------------------------------------------------------------


class IcpConfig(_Section):
    """Point-to-plane ICP (slam/icp.py) and its data-driven covariance (Censi, ICRA 2007)."""

    max_correspondence_m: float = Field(0.5, gt=0.0)  # last (strict) correspondence distance [m]
    coarse_correspondence_m: float = Field(1.0, gt=0.0)  # first stage of the front end [m]
    max_iterations: int = Field(50, ge=1)  # per stage
    min_fitness: float = Field(0.5, ge=0.0, le=1.0)  # fraction of source points matched
    max_rmse_m: float = Field(0.15, gt=0.0)  # RMS point-to-plane residual [m]
    normal_neighbours: int = Field(10, ge=3)  # k of the in-plane PCA normals
    sigma_floor_m: float = Field(0.01, gt=0.0)  # floor of the residual std s [m]
    covariance_inflation: float = Field(20.0, ge=1.0)  # correlated-residual factor [-]
    min_sigma_xy_m: float = Field(0.01, gt=0.0)  # added in quadrature to the edge: unmodelled
    min_sigma_theta_rad: float = Field(0.005, gt=0.0)  # errors (timing, beam layout) [m, rad]
    # degeneracy (Zhang et al., ICRA 2016): translation eigenvalue of J^T J / N below this -> the
    # estimate keeps the seed along that direction and gets degenerate_sigma_m there [-, m]
    degeneracy_eigenvalue: float = Field(0.04, ge=0.0)
    degenerate_sigma_m: float = Field(10.0, gt=0.0)
    # front end: Tukey's biweight width c (slam/icp.py), residuals beyond c get no weight; 0 =
    # least squares. c must exceed the residuals of true pairs at the seed (a real robot's
    # odometry is off by decimetres between keyframes), else IRLS freezes there: 0.1 m lost
    # fr079's loops (0.17 m relation error), 0.3 m kept them (0.059 m) [m]
    tukey_c_m: float = Field(0.3, ge=0.0)


class FrontEndConfig(_Section):
    """Keyframing, scan-to-submap registration and the keyframe point map."""

    keyframe_distance_m: float = Field(0.4, gt=0.0)  # travel that makes a new keyframe [m]
    keyframe_rotation_rad: float = Field(0.3, gt=0.0)  # ... or this rotation [rad]
    voxel_size_m: float = Field(0.05, gt=0.0)  # keyframe scans and the map are voxelised [m]
    submap_keyframes: int = Field(4, ge=1)  # ICP target: the last N keyframes
    map_revoxelise_every: int = Field(10, ge=1)  # incremental map: re-voxelise every N keyframes
    # an ICP result the checks reject is retried from the best pose of a correlative search
    # over a window from standing still to the odometry's prediction, widened by this many of
    # its standard deviations (slam_mapper: wheel slip); 0: no retry [-]
    retry_window_sigmas: float = Field(3.0, ge=0.0)
    icp: IcpConfig = IcpConfig()


class OdometryConfig(_Section):
    """Odometry factor: the four-alpha model (Thrun et al., Probabilistic Robotics, Table 5.6)
    on the keyframe increment, rot std = a1 |rot| + a2 trans, trans std = a3 trans +
    a4 (|rot1| + |rot2|), times a scale s estimated from the data (slam/odometry_noise.py).

    The robot does not know its true noise (issue 14): these defaults are NOT the simulator's
    (``sim.odometry``: 0.05, 0.02, 0.05, 0.01) but a conservative guess, 1.6x to 3x larger and
    of a different shape, that the estimated scale s then shrinks to what the scan matches show
    (clipped to ``scale_bounds``); until ``scale_min_samples`` increments it stays at s = 1."""

    alpha1: float = Field(0.08, ge=0.0)  # rotation noise from rotation [rad/rad]
    alpha2: float = Field(0.04, ge=0.0)  # rotation noise from translation [rad/m]
    alpha3: float = Field(0.08, ge=0.0)  # translation noise from translation [m/m]
    alpha4: float = Field(0.03, ge=0.0)  # translation noise from rotation [m/rad]
    sigma_floor_xy_m: float = Field(0.005, gt=0.0)  # [m]
    sigma_floor_theta_rad: float = Field(0.002, gt=0.0)  # [rad]
    # s from the accepted ICP increments: s^2 = median(d^T Sigma^-1 d) / chi2.ppf(0.5, 3)
    estimate_scale: bool = True
    scale_min_samples: int = Field(20, ge=3)  # increments before the estimate is used
    scale_window: int = Field(200, ge=3)  # the estimate uses the latest N increments
    scale_bounds: tuple[float, float] = (0.5, 20.0)  # s is clipped to this range [-]
    initial_scale: float = Field(1.0, gt=0.0)  # s before enough samples [-]


class LoopClosureConfig(_Section):
    """Place recognition, correlative verification and pairwise consistency (loop_closure.py)."""

    # candidates: keyframes older than exclude_recent, searched every search_every keyframes
    exclude_recent: int = Field(30, ge=1)  # [keyframes]
    search_every: int = Field(2, ge=1)  # [keyframes]
    max_candidates: int = Field(2, ge=1)  # verified per search
    # drift window r_ij = window_base_m + window_growth * s * alpha3 * D_ij: D_ij the graph chain
    # length [m], s alpha3 the odometry's translational noise per metre with the scale s that is
    # estimated from the data (OdometryConfig), window_growth its multiple [-]
    window_base_m: float = Field(3.0, gt=0.0)  # [m]
    window_growth: float = Field(2.0, ge=0.0)  # [-] two odometry sigmas per metre
    # Scan Context descriptor (Kim & Kim, IROS 2018) of the local map of the last keyframes
    descriptor_keyframes: int = Field(10, ge=1)  # keyframes in the descriptor's local map
    descriptor_rings: int = Field(20, ge=2)
    descriptor_sectors: int = Field(60, ge=4)
    descriptor_radius_m: float = Field(10.0, gt=0.0)  # [m]
    descriptor_neighbours: int = Field(5, ge=1)  # ring-key kd-tree neighbours
    max_descriptor_distance: float = Field(0.5, gt=0.0, le=1.0)  # 1 - cosine similarity [-]
    # correlative scan matcher (Olson ICRA 2009; Hess et al. ICRA 2016) on the candidate submap
    submap_half_width: int = Field(10, ge=0)  # target: keyframes i-w .. i+w
    submap_radius_m: float = Field(15.0, gt=0.0)  # target points within this of keyframe i [m]
    csm_resolution_m: float = Field(0.05, gt=0.0)  # likelihood grid cell [m]
    csm_sigma_m: float = Field(0.1, gt=0.0)  # likelihood exp(-d^2 / 2 sigma^2) [m]
    csm_coarse_cells: int = Field(8, ge=2)  # branch-and-bound block: k x k fine cells
    csm_max_blocks: int = Field(1024, ge=1)  # blocks expanded at most (highest bounds first)
    csm_window_xy_m: float = Field(3.0, gt=0.0)  # translation half-window [m]
    csm_window_theta_rad: float = Field(0.35, gt=0.0)  # rotation half-window [rad] (20 deg)
    csm_theta_step_rad: float = Field(0.00873, gt=0.0)  # rotation step [rad] (0.5 deg)
    # query: the last query_keyframes keyframes in j's frame, voxelised (1: j's scan alone)
    query_keyframes: int = Field(5, ge=1)
    query_voxel_m: float = Field(0.05, gt=0.0)  # [m]
    csm_query_voxel_m: float = Field(0.15, gt=0.0)  # query points thinned to this [m]
    csm_max_points: int = Field(150, ge=10)  # ... and to at most this many (even stride)
    csm_min_score: float = Field(0.5, ge=0.0, le=1.0)  # mean likelihood of the query points
    # ratio test (Lowe 2004) as evidence: the best peak must explain this many query points
    # more than the second-best peak beyond the ICP basin (correspondence_m), N (s1 - s2) [points]
    csm_min_evidence_points: float = Field(3.0, ge=0.0)
    # ICP refinement and acceptance
    correspondence_m: float = Field(0.5, gt=0.0)  # first loop ICP distance [m] (halved per stage)
    icp_stages: int = Field(3, ge=1)
    min_fitness: float = Field(0.6, ge=0.0, le=1.0)
    max_rmse_m: float = Field(0.06, gt=0.0)  # [m]
    min_overlap: float = Field(0.3, ge=0.0, le=1.0)
    overlap_radius_m: float = Field(0.1, gt=0.0)  # partner radius of the overlap test [m]
    # pairwise consistency (Mangelson et al., "Pairwise consistency maximization", ICRA 2018)
    consistency_probability: float = Field(0.99, gt=0.0, lt=1.0)  # chi2 gate (3 dof)
    consistency_max_gap: int = Field(60, ge=1)  # closures compared if j's differ this little
    consistency_min_separation: int = Field(1, ge=1)  # ... and this much (other data)
    # a closure that corrects the estimate by more than its chain's drift explains (and than
    # correspondence_m; always beyond window_base_m) needs a partner from independent data:
    # query maps sharing at most this fraction of points (overlap_fraction at
    # overlap_radius_m); a robot back where it was sees the same walls, not new evidence
    consistency_max_shared: float = Field(0.5, ge=0.0, le=1.0)
    chain_sigma_xy_m2_per_m: float = Field(0.0004, gt=0.0)  # local chain var growth [m^2/m]
    chain_sigma_theta_rad2_per_m: float = Field(0.0001, gt=0.0)  # [rad^2/m]


class BackEndConfig(_Section):
    """GTSAM iSAM2 with robust loop factors; batch GNC after a large correction."""

    prior_sigma_xy_m: float = Field(0.01, gt=0.0)  # [m]
    prior_sigma_theta_rad: float = Field(0.01, gt=0.0)  # [rad]
    robust_kernel: str = Field("cauchy", pattern="^(huber|cauchy)$")  # on loop factors
    # kernel width (whitened): sqrt(chi2.ppf(0.999, 3)) = 4.03, so a closure inside the
    # 3-dof 99.9 % gate keeps most of its weight and only a residual beyond it is discounted
    robust_k: float = Field(4.03, gt=0.0)
    # a closure whose residual at the current estimate exceeds this triggers a batch
    # re-optimisation of the whole graph (pose_graph.batch_reoptimise) [m]
    batch_correction_m: float = Field(0.5, gt=0.0)
    outlier_probability: float = Field(0.999, gt=0.0, lt=1.0)  # chi2 gate (3 dof) of loops


class RealLogConfig(_Section):
    """What only real logs need (eval/log_slam.py, io/carmen.py)."""

    grid_range_m: float = Field(30.0, gt=0.0)  # occupancy ray length [m]


class SlamConfig(_Section):
    """Pose-graph SLAM, by role: front end, odometry, loop closure, back end, real logs."""

    front_end: FrontEndConfig = FrontEndConfig()
    odometry: OdometryConfig = OdometryConfig()
    loop_closure: LoopClosureConfig = LoopClosureConfig()
    back_end: BackEndConfig = BackEndConfig()
    real_log: RealLogConfig = RealLogConfig()


class GapConfig(_Section):
    """Gap sensor and tracker (paper section IV)."""

    theta_d_rad: float = Field(math.radians(1.0), gt=0.0)  # angular bin width of rho(theta)
    threshold_T_m: float = Field(0.5, gt=0.0)  # |d rho| per bin above which a gap is declared
    r_max_m: float = Field(8.0, gt=0.0)  # visibility horizon of the map-based gap sensor
    min_clearance_m: float = Field(0.5, gt=0.0)  # openings narrower than this are unpassable
    knn_n: int = Field(30, ge=3)  # n of K(m_k, g_k)
    knn_radius_m: float = Field(1.0, gt=0.0)  # R of K(m_k, g_k)
    gamma_major_scale: float = Field(2.0, ge=1.0)  # D: exaggeration of the major axis
    gamma_floor_m2: float = Field(1e-4, gt=0.0)  # eigenvalue floor so Gamma is never singular
    measurement_sigma_m: float = Field(0.05, gt=0.0)
    gate_probability: float = Field(0.95, gt=0.0, lt=1.0)  # NN chi-square gate
    loose_gate_probability: float = Field(0.999, gt=0.0, lt=1.0)  # gamma of matrix A
    confirm_after: int = Field(3, ge=1)  # persistence N
    disappear_after: int = Field(3, ge=1)  # M missed steps
    point_radius_m: float = Field(0.06, ge=0.0)  # a map point blocks the bins of this disc
    hole_fill_bins: int = Field(2, ge=0)  # empty runs of rho this short between hits are filled
    hole_max_chord_m: float = Field(0.25, ge=0.0)  # ... or runs whose bounding points are closer
    continuity_radius_m: float = Field(0.15, gt=0.0)  # a jump bridged by map points is no gap


class ExploreConfig(_Section):
    # a safety cap (runs end by the completion test): None scales it with the building, as
    # the path to explore it grows with its floor area -- max(min_steps, steps_per_m2 x the
    # world's free area), explore.run.step_cap; a fixed 8,000 cut off the 51 x 58 m
    # collection1 plan still exploring at coverage 0.97
    max_steps: int | None = Field(None, ge=1)
    min_steps: int = Field(8000, ge=1)
    steps_per_m2: float = Field(20.0, gt=0.0)
    return_home: bool = False  # drive back to the start when exploration ends
    max_path_m: float | None = Field(None, gt=0.0)  # stop at this odometry path [m] ("budget")
    strategy: str = Field("gnt", pattern="^(gnt|frontier)$")
    mapping: str = Field("slam", pattern="^(slam|odometry|ground-truth)$")
    round_covariance: bool = False  # ablation: Gamma replaced by a fixed round covariance
    look_around: bool = True  # turn once on the spot before choosing the first goal
    # price a strategy's targets once per map, carried to the robot's position to first order
    # (Mission._pricing_pose), instead of a Dijkstra from every cell the robot enters: GNT's
    # stage -13 % on nine real plans, but their path to 95 % +3.9 % (t 2.2): off
    price_once_per_map: bool = False
    coverage_resolution_m: float = Field(0.05, gt=0.0)
    # the evaluation's coverage raster of the whole true world must fit this [MiB]; a bigger
    # world is refused with a WorldError before anything is allocated
    memory_budget_mib: float = Field(4096.0, gt=0.0)


class RerunConfig(_Section):
    """What ``--rrd`` / ``--viewer`` record (gnt_slam/viz/rerun_log.py), and how often: the
    heavy entities every few steps, so that recording does not dominate a step's time."""

    map_every_steps: int = Field(10, ge=1)  # point map and estimated trajectory [steps]
    grid_every_steps: int = Field(25, ge=1)  # occupancy grid image [steps]
    tree_every_steps: int = Field(5, ge=1)  # Gap Navigation Tree graph [steps]
    map_every_scans: int = Field(50, ge=1)  # log SLAM: map and keyframe trajectory [scans]


class GntSlamConfig(_Section):
    """Root of the configuration tree."""

    seed: int = 0
    sim: SimConfig = SimConfig()
    slam: SlamConfig = SlamConfig()
    gaps: GapConfig = GapConfig()
    gnt: GntConfig = GntConfig()
    planning: PlanningConfig = PlanningConfig()
    frontier: FrontierConfig = FrontierConfig()
    explore: ExploreConfig = ExploreConfig()
    rerun: RerunConfig = RerunConfig()


def format_validation(err: ValidationError) -> str:
    parts = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "<root>"
        parts.append(f"{loc}: {e['msg']}")
    return "; ".join(parts)


def config_from_dict(data: dict[str, Any] | None, path: str | Path | None = None) -> GntSlamConfig:
    """Validate a nested dict into the config tree; errors name the field."""
    try:
        return GntSlamConfig.model_validate(data or {})
    except ValidationError as err:
        raise ConfigError(format_validation(err), path) from None


def load_config(path: str | Path | None) -> GntSlamConfig:
    """Load a YAML config (partial trees are filled with defaults); None gives defaults."""
    if path is None:
        return GntSlamConfig()
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError("config file not found", path) from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"cannot read the file ({err.__class__.__name__})", path) from None
    except yaml.YAMLError as err:
        raise ConfigError(f"not valid YAML ({err.__class__.__name__})", path) from None
    if data is not None and not isinstance(data, dict):
        raise ConfigError("top level must be a mapping", path)
    return config_from_dict(data, path)


def dump_config(config: GntSlamConfig) -> str:
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)


def save_config(config: GntSlamConfig, path: str | Path) -> None:
    Path(path).write_text(dump_config(config))
