"""Plain-numpy oracles of the tyre prior's kernels: the stiffness factors' consider term and
learning (:mod:`mu_can.estimator.stiffness`), and the force shape's floor and reported
mid-range error (:mod:`mu_can.estimator.shape_error`), written from their module docstrings."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mu_can.estimator.stiffness import LEARN_MIN_ACCEL_MPS2, LOG_STEP
from mu_can.vehicle.parameters import TyreParameters, VehicleParameters
from tests.oracles import vehicle_model

Array = NDArray[np.float64]


def stiffness_jacobian(
    v: VehicleParameters, t: TyreParameters, x: Array, scales: Array, inputs: dict[str, object]
) -> Array:
    """J = dz / d ln(factor) (3, 4) by central differences of the measurement oracle."""
    jacobian = np.zeros((3, 4))
    for j in range(4):
        up, down = scales.copy(), scales.copy()
        up[j] *= np.exp(LOG_STEP)
        down[j] *= np.exp(-LOG_STEP)
        z_up = vehicle_model.measure_at_loads(v, t, x[None, :], scales=up, **inputs)[0]
        z_down = vehicle_model.measure_at_loads(v, t, x[None, :], scales=down, **inputs)[0]
        jacobian[:, j] = (z_up - z_down) / (2 * LOG_STEP)
    return jacobian


def consider(r: Array, jacobian: Array, p_theta: Array) -> Array:
    """R + J P_theta J^T."""
    return r + jacobian @ p_theta @ jacobian.T


def learn(
    theta: Array, p_theta: Array, jacobian: Array, z: Array, predicted: Array,
    row_variance: Array, growth: float, prior: float, bound: float,
) -> tuple[Array, Array]:
    """The longitudinal factors' random walk (capped at the prior) and the rows' scalar
    updates on the longitudinal columns of J; theta within +-bound."""
    theta, p_theta, predicted = theta.copy(), p_theta.copy(), predicted.copy()
    for j in (0, 1):
        p_theta[j, j] = min(p_theta[j, j] + growth, prior)
    if abs(z[0]) < LEARN_MIN_ACCEL_MPS2:
        return theta, p_theta
    for row in range(3):
        h = np.zeros(4)
        h[:2] = jacobian[row, :2]
        s = h @ p_theta @ h + row_variance[row]
        gain = p_theta @ h / s
        nu = z[row] - predicted[row]
        theta = theta + gain * nu
        p_theta = p_theta - np.outer(gain, gain) * s
        predicted[row + 1 :] += jacobian[row + 1 :] @ (gain * nu)
    return np.clip(theta, -bound, bound), p_theta


def _shape_deficit(share: float, x: Array, covariance: Array, reference: Array) -> float:
    """d = max_w((share max(mu_w, ref_w))^2 - P_ww, 0)."""
    return max(0.0, float(np.max((share * np.maximum(x[:4], reference)) ** 2
                                 - np.diagonal(covariance)[:4])))


def shape_floor(share: float, x: Array, covariance: Array, reference: Array) -> Array:
    """P_mu + d 1 1^T with d = max_w((share max(mu_w, ref_w))^2 - P_ww, 0)."""
    covariance = covariance.copy()
    deficit = _shape_deficit(share, x, covariance, reference)
    covariance[:4, :4] += deficit
    return covariance


def reported_shape_bias(share: float, x: Array, covariance: Array, reference: Array,
                        std: Array) -> Array:
    """The reported std (4,), each variance raised by
    d = max_w((share max(mu_w, ref_w))^2 - P_ww, 0) where d > 0."""
    deficit = _shape_deficit(share, x, covariance, reference)
    if deficit == 0.0:
        return std.copy()
    return np.sqrt(np.diagonal(covariance)[:4] + deficit)
