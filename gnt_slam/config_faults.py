"""The simulator's fault configuration (``sim.faults``): laser, odometry and event faults, and
the named presets of ``--faults``. Part of the one configuration tree of :mod:`gnt_slam.config`,
which re-exports every name here; kept apart because it is one idea of its own.
"""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field

from gnt_slam.config_section import Section as _Section
from gnt_slam.errors import ConfigError


class LaserFaultsConfig(_Section):
    """Laser faults: the beam model mixture of Thrun, Burgard & Fox, Probabilistic Robotics,
    sec. 6.3 (z_hit, z_short, z_max, z_rand), plus dropped beams, lost scans and a time offset.

    Each beam that would hit a wall is, independently: a no-return (z_max; black or glassy
    surfaces, grazing incidence) with ``no_return_prob``; a short return (z_short; people, dust,
    p(z) = lambda exp(-lambda z) truncated at the true range, eq. 6.7) with ``short_prob``; a
    random reading (z_rand; uniform on [0, max range), crosstalk) with ``random_prob``; else the
    Gaussian hit (z_hit) of LaserConfig. Beams that see no wall can still be short or random.
    """

    no_return_prob: float = Field(0.0, ge=0.0, le=1.0)  # z_max share of wall hits [-]
    no_return_as_inf: bool = False  # report a no-return as +inf (else as max_range_m)
    short_prob: float = Field(0.0, ge=0.0, le=1.0)  # z_short share of beams [-]
    short_rate_per_m: float = Field(0.5, gt=0.0)  # lambda_short of eq. 6.7 [1/m]
    random_prob: float = Field(0.0, ge=0.0, le=1.0)  # z_rand share of beams [-]
    dropout_prob: float = Field(0.0, ge=0.0, le=1.0)  # a beam with no reading at all (NaN) [-]
    scan_dropout_prob: float = Field(0.0, ge=0.0, le=1.0)  # whole scan lost (all NaN) [1/step]
    # the scan is captured this long before the odometry reading it is paired with (driver
    # latency nobody compensated); less than one simulator step [s]
    time_offset_s: float = Field(0.0, ge=0.0)


class OdometryFaultsConfig(_Section):
    """Odometry faults of a differential drive: systematic errors (Borenstein & Feng, "Measurement
    and correction of systematic odometry errors in mobile robots", IEEE T-RA 12(6), 1996: unequal
    wheel diameters and an uncertain wheelbase), slip spikes, and a blocked robot whose wheels
    keep turning (the odometry reports motion the robot did not make)."""

    # the wheel radius the odometry assumes is this fraction larger than the true one: every
    # reported distance is (1 + e) times the true one [-]
    wheel_radius_error: float = Field(0.0, ge=-0.2, le=0.2)
    # right minus left wheel radius error (Borenstein's E_d - 1): a straight drive reports a
    # curve [-]
    wheel_radius_difference: float = Field(0.0, ge=-0.2, le=0.2)
    # the track width the odometry assumes is this fraction larger than the true one: reported
    # rotation is (1 + e_r) / (1 + e_b) times the true one [-]
    track_width_error: float = Field(0.0, ge=-0.2, le=0.2)
    track_width_m: float = Field(0.35, gt=0.0)  # true wheel separation [m]
    slip_prob: float = Field(0.0, ge=0.0, le=1.0)  # a slip spike this step [1/step]
    slip_max_fraction: float = Field(0.5, ge=0.0)  # spike adds U(0, f) of the step's travel [-]
    slip_rotation_std_rad: float = Field(0.05, ge=0.0)  # heading error of a spike [rad]
    # blocked by a wall: the odometry reports U(0, f) of the commanded motion, not zero [-]
    collision_slip_fraction: float = Field(0.0, ge=0.0, le=1.0)


class EventFaultsConfig(_Section):
    """Rare events: false loop closures injected into the SLAM back end (perceptual aliasing of
    a front end that is confidently wrong; explore/fault_injection.py) and a kidnapped robot (the
    TRUE robot teleported by a seeded offset; the robot side sees only the consequences)."""

    false_closures: int = Field(0, ge=0)  # injected closures per run [-]
    false_closure_first_keyframe: int = Field(40, ge=1)  # injected at keyframes drawn from
    false_closure_span_keyframes: int = Field(100, ge=1)  # [first, first + span) [keyframes]
    false_closure_min_separation: int = Field(30, ge=1)  # i is this much older than j [keyframes]
    false_closure_error_m: float = Field(2.0, ge=0.0)  # wrong by this much [m] ...
    false_closure_error_rad: float = Field(0.5, ge=0.0)  # ... and this much [rad]
    false_closure_sigma_m: float = Field(0.02, gt=0.0)  # the confidence it claims [m]
    false_closure_sigma_rad: float = Field(0.01, gt=0.0)  # [rad]
    kidnap_at_step: int | None = Field(None, ge=1)  # teleport the true robot after this step
    kidnap_distance_m: float = Field(1.0, ge=0.0)  # by this far in a seeded direction [m]
    kidnap_rotation_rad: float = Field(0.3, ge=0.0)  # and turned by +- this [rad]
    # evaluation: relocalised when the estimate comes back within this of the truth [m]
    relocalised_within_m: float = Field(0.5, gt=0.0)


class FaultPreset(StrEnum):
    NONE = "none"
    REALISTIC = "realistic"
    HARSH = "harsh"
    CUSTOM = "custom"


class FaultsConfig(_Section):
    """Everything that makes the simulated robot less kind than a simulator (issue 14). All
    draws come from child generators spawned from the simulator's seeded Generator, one per
    fault, so each fault changes only its own effect and ``none`` draws nothing."""

    preset: FaultPreset = FaultPreset.NONE  # the named preset these values came from
    laser: LaserFaultsConfig = LaserFaultsConfig()
    odometry: OdometryFaultsConfig = OdometryFaultsConfig()
    events: EventFaultsConfig = EventFaultsConfig()


# the named presets (DESIGN.md `--faults`): a partial tree over the defaults. realistic: an
# indoor robot on a good day (1-2 % systematic odometry, a few % odd beams, a lost scan now and
# then); harsh: a worn robot in a crowded building, plus a false closure and a kidnap.
FAULT_PRESETS: dict[FaultPreset, dict] = {
    FaultPreset.NONE: {},
    FaultPreset.REALISTIC: {
        "laser": {"no_return_prob": 0.02, "short_prob": 0.02, "random_prob": 0.005,
                  "dropout_prob": 0.01, "scan_dropout_prob": 0.01, "time_offset_s": 0.02},
        "odometry": {"wheel_radius_error": 0.01, "wheel_radius_difference": 0.005,
                     "track_width_error": 0.015, "slip_prob": 0.01,
                     "collision_slip_fraction": 0.3},
    },
    FaultPreset.HARSH: {
        "laser": {"no_return_prob": 0.05, "short_prob": 0.05, "random_prob": 0.01,
                  "dropout_prob": 0.03, "scan_dropout_prob": 0.05, "time_offset_s": 0.05},
        "odometry": {"wheel_radius_error": 0.03, "wheel_radius_difference": 0.01,
                     "track_width_error": 0.03, "slip_prob": 0.03,
                     "collision_slip_fraction": 0.6},
        "events": {"false_closures": 2, "kidnap_at_step": 300},
    },
}


def fault_preset(name: str | FaultPreset) -> FaultsConfig:
    """The named preset as a FaultsConfig; ConfigError for an unknown name."""
    try:
        preset = FaultPreset(name)
        overrides = FAULT_PRESETS[preset]
    except (ValueError, KeyError):
        names = ", ".join(str(p) for p in FAULT_PRESETS)
        raise ConfigError(f"--faults: unknown preset {name!r} (choose from {names})") from None
    return FaultsConfig.model_validate({**overrides, "preset": preset})
