"""The axle and road levels of the estimate: linear combinations of the four wheels' mu.

Each level is l = w . mu, its std sum_i w_i sigma_i over the wheels' reported stds: the std
of wheels fully correlated, the most that their stds allow (sqrt(w^T P w) never exceeds it).
What the body's accelerations identify best are sums of the wheels' forces, and P's
w^T P w says so; but P holds only the correlation the model gives the wheels. What the model
lacks (the tyre's shape and its stiffness, the speed's scale: one error per car or per axle)
biases every wheel alike and does not average out over a level's wheels, so a level is never
reported better known than its wheels. The wheels' reported std holds the tyre shape's error
(:mod:`~mu_can.estimator.shape_error`), and so every level holds it too.

- An axle is the plain mean of its two wheels.
- The road is the load-weighted mean, w_i = F_zi / sum F_z: at the limit the car's
  acceleration is sum mu_i F_zi / m, so that is the mean the measurements bound, and the
  one :mod:`mu_can.estimator.floor`'s ``mu_in_use`` is a floor of.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mu_can import lazy_numba as numba

L_MU_FRONT = 0
L_MU_REAR = 1
L_MU_ROAD = 2
L_STD_FRONT = 3
L_STD_REAR = 4
L_STD_ROAD = 5
L_MU_IN_USE = 6
L_SIZE = 7
"""Slots of the levels vector, in the estimate table's order (INTERFACE section 3)."""

N_LEVELS = 3
"""Front axle, rear axle, road: the means in slots 0..2, their stds in 3..5."""


@numba.njit(cache=True, nogil=True)
def level(
    x: NDArray[np.float64], std: NDArray[np.float64], w: NDArray[np.float64]
) -> tuple[float, float]:
    """Mean w . mu and std sum_i w_i sigma_i (module docstring) of the combination ``w`` (4,),
    non-negative, of the mu states, the first four of ``x``, whose reported stds are ``std``
    (4,)."""
    mean = 0.0
    level_std = 0.0
    for i in range(4):
        mean += w[i] * x[i]
        level_std += w[i] * std[i]
    return mean, level_std


@numba.njit(cache=True, nogil=True)
def write_levels(
    x: NDArray[np.float64],
    std: NDArray[np.float64],
    load_weights: NDArray[np.float64],
    floor: float,
    axle_weights: NDArray[np.float64],
    levels: NDArray[np.float64],
) -> None:
    """Write the axle and road levels and ``floor`` into ``levels`` (L_SIZE,), from the
    wheels' estimates ``x`` and their reported stds ``std`` (4,).

    ``load_weights`` (4,) are the road's weights, ``axle_weights`` (2, 4) the axles' (work
    space of constant content: 1/2 on the axle's two wheels).
    """
    levels[L_MU_FRONT], levels[L_STD_FRONT] = level(x, std, axle_weights[0])
    levels[L_MU_REAR], levels[L_STD_REAR] = level(x, std, axle_weights[1])
    levels[L_MU_ROAD], levels[L_STD_ROAD] = level(x, std, load_weights)
    levels[L_MU_IN_USE] = floor


def axle_weights() -> NDArray[np.float64]:
    """(2, 4): the front axle's and the rear axle's weights on FL, FR, RL, RR."""
    return np.array([[0.5, 0.5, 0.0, 0.0], [0.0, 0.0, 0.5, 0.5]])
