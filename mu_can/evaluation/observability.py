"""What a drive lets any estimator know about each wheel's mu: the Cramer-Rao bound.

For a constant mu and measurements z_k = h_k(mu) + v_k, v_k ~ N(0, R_k), the error
covariance of any unbiased estimator is at least the inverse of the Fisher information
sum_k H_k^T R_k^-1 H_k, H_k = dh_k / dmu at the true mu. The Gaussian prior's information
is added, as in van Trees' Bayesian bound (here at the truth, not averaged over the prior),
so that a wheel no measurement informs keeps the prior's std. Taken with the estimator's own
measurement model (eq. 1, the Jacobian of eq. 12) the bound is optimistic twice over: the
other states (v_x, v_y) count as known, and mu as constant (no process noise). An estimate
whose std sits near the bound is limited by the drive and the sensors, not by the filter.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


class FisherInformation:
    """The information about the four wheels' mu, banked one measurement at a time.

    Parameters
    ----------
    prior_std
        One-sigma of the independent Gaussian prior on each wheel's mu (the filter's
        ``mu_initial_std``); its information starts the bank.
    """

    def __init__(self, prior_std: float) -> None:
        if not prior_std > 0.0:
            raise ValueError(f"prior_std must be positive, not {prior_std!r}")
        self._prior_information = 1.0 / prior_std**2
        self.matrix = np.eye(4) * self._prior_information
        """(4, 4) banked information: the prior's plus every measurement's since the last
        :meth:`restart`."""

    def restart(self) -> None:
        """Forget every measurement (the truth changed): the prior's information alone."""
        self.matrix[:, :] = np.eye(4) * self._prior_information

    def add(self, jacobian: NDArray[np.float64], covariance: NDArray[np.float64]) -> None:
        """Bank one measurement: ``jacobian`` (m, 4) dz / dmu, ``covariance`` (m, m) of z."""
        self.matrix += jacobian.T @ np.linalg.solve(covariance, jacobian)

    def bound_std(self) -> NDArray[np.float64]:
        """(4,) the least one-sigma error of each wheel's mu an unbiased estimator can reach."""
        return np.sqrt(np.diag(np.linalg.solve(self.matrix, np.eye(4))))

    def bound_mean_std(self) -> float:
        """The least one-sigma error of the four wheels' mean (the road's mu), likewise."""
        ones = np.full(4, 0.25)
        return float(np.sqrt(ones @ np.linalg.solve(self.matrix, ones)))
