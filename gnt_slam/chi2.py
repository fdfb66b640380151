"""Chi-square quantiles without importing scipy.stats (which costs about half a second).

The chi-square distribution with k degrees of freedom is the gamma distribution of shape k/2
and scale 2, so its quantile is chi2.ppf(p, k) = 2 P^-1(k/2, p), where P^-1 is the inverse of
the regularised lower incomplete gamma function (Abramowitz & Stegun 26.4.19)."""

from __future__ import annotations

from scipy.special import gammaincinv


def chi2_ppf(probability: float, dof: int) -> float:
    """The ``probability`` quantile of the chi-square distribution with ``dof`` degrees."""
    return float(2.0 * gammaincinv(0.5 * dof, probability))
