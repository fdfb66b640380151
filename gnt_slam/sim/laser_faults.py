"""Laser faults: the beam model mixture of Thrun, Burgard & Fox, *Probabilistic Robotics*
(MIT Press 2005), sec. 6.3, used generatively, plus dropped beams and lost scans.

Ch. 6.3 writes a beam's likelihood as the mixture
    p(z | x, m) = z_hit p_hit + z_short p_short + z_max p_max + z_rand p_rand,
with p_hit the Gaussian around the true range r (LaserConfig's noise), p_short the truncated
exponential lambda exp(-lambda z) / (1 - exp(-lambda r)) on [0, r] (eq. 6.7: people, dust,
anything not in the map in front of the wall), p_max a point mass at max range (eq. 6.8: no
return from black or glassy surfaces and grazing incidence), p_rand uniform on [0, z_max)
(eq. 6.9: crosstalk, phantom readings). Sampling it: each beam draws one component.

Where the beam sees no wall within range there is nothing to miss (z_max is only for hits),
but a short or random reading can still appear. A no-return is reported as max range (SICK and
Hokuyo ROS drivers) or, with ``no_return_as_inf``, as +inf (REP 117; then every max-range
reading is +inf, since the driver cannot tell the two apart); a dropped beam is NaN, a lost
scan is all NaN.
"""

from __future__ import annotations

import numpy as np

from gnt_slam.config import LaserFaultsConfig


def sample_short_range(true_m: np.ndarray, rate_per_m: float,
                       rng: np.random.Generator) -> np.ndarray:
    """Draws of p_short (eq. 6.7) by inversion: z = -ln(1 - u (1 - exp(-lambda r))) / lambda."""
    u = rng.random(true_m.shape)
    return -np.log1p(-u * -np.expm1(-rate_per_m * true_m)) / rate_per_m


def apply_beam_faults(ranges_m: np.ndarray, true_m: np.ndarray, max_range_m: float,
                      config: LaserFaultsConfig, rng: np.random.Generator) -> np.ndarray:
    """The scan's ranges with each beam's mixture component drawn (module docstring); the
    input is not modified. ``true_m`` are the noise-free ranges (max range: no wall)."""
    out = np.asarray(ranges_m, dtype=float).copy()
    n = out.size
    u = rng.random(n)  # one draw per beam picks its component
    hit = true_m < max_range_m
    # cumulative thresholds: [short | random | no-return | hit]
    short = u < config.short_prob
    rand = ~short & (u < config.short_prob + config.random_prob)
    no_return = hit & ~short & ~rand & (
        u < config.short_prob + config.random_prob + config.no_return_prob)
    if short.any():
        out[short] = sample_short_range(true_m[short], config.short_rate_per_m, rng)
    if rand.any():
        out[rand] = rng.uniform(0.0, max_range_m, size=int(rand.sum()))
    out[no_return] = max_range_m
    if config.no_return_as_inf:  # the driver cannot tell "nothing in range" from "no echo"
        with np.errstate(invalid="ignore"):
            out[out >= max_range_m] = np.inf
    if config.dropout_prob > 0.0:
        out[rng.random(n) < config.dropout_prob] = np.nan
    return out


def scan_is_lost(config: LaserFaultsConfig, rng: np.random.Generator) -> bool:
    """True with probability ``scan_dropout_prob``: the driver delivered nothing this step."""
    return config.scan_dropout_prob > 0.0 and bool(rng.random() < config.scan_dropout_prob)
