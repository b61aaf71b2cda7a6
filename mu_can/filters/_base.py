"""State, argument checks and preallocated buffers shared by the three filters."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mu_can.filters._kernels import (
    ROW_INNOVATION,
    ROW_PREDICTED,
    SLICE_PYY,
    SLICE_PYY_FACTOR,
    STATUS_NON_FINITE,
    STATUS_NOT_PD,
)

_Scalar = TypeVar("_Scalar", bound=np.generic)

# P0, Q and R must be symmetric to this fraction of their largest entry; the stored copy is
# then symmetrised exactly.
_SYMMETRY_RTOL = 1e-10
# Q may be singular (a random walk acting on some states only); eigenvalues down to this
# fraction of its largest entry below zero count as round-off.
_SEMIDEFINITE_RTOL = 1e-12


def _real_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """A C-contiguous float64 copy of ``value``, or ValueError if it is not real numbers."""
    array = np.asarray(value)
    if array.dtype == np.bool_ or not (
        np.issubdtype(array.dtype, np.integer) or np.issubdtype(array.dtype, np.floating)
    ):
        raise ValueError(f"{name} must hold real numbers, got dtype {array.dtype}")
    return np.array(array, dtype=np.float64, order="C")


def _state_vector(name: str, value: ArrayLike, n: int | None = None) -> NDArray[np.float64]:
    """Checked finite (n,) copy of ``value``; any n >= 1 if ``n`` is None."""
    vector = _real_array(name, value)
    if vector.ndim != 1 or vector.size == 0 or (n is not None and vector.shape != (n,)):
        expected = "(n,) with n >= 1" if n is None else f"({n},)"
        raise ValueError(f"{name} must have shape {expected}, got {vector.shape}")
    if not np.all(np.isfinite(vector)):
        raise ValueError(f"{name} must be finite")
    return vector


def _covariance(name: str, value: ArrayLike, n: int | None, definite: bool) -> NDArray[np.float64]:
    """Checked symmetric copy of the covariance ``value``, (n, n) or any square if n is None.

    ``definite`` asks for positive definite (P0, R) rather than semidefinite (Q).
    """
    matrix = _real_array(name, value)
    square = matrix.ndim == 2 and matrix.shape[0] == matrix.shape[1] and matrix.size > 0
    if not square or (n is not None and matrix.shape != (n, n)):
        expected = "square (m, m) with m >= 1" if n is None else f"({n}, {n})"
        raise ValueError(f"{name} must have shape {expected}, got {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise ValueError(f"{name} must be finite")
    scale = float(np.max(np.abs(matrix)))
    if np.max(np.abs(matrix - matrix.T)) > _SYMMETRY_RTOL * scale:
        raise ValueError(f"{name} must be symmetric")
    matrix = 0.5 * (matrix + matrix.T)
    if definite:
        try:
            np.linalg.cholesky(matrix)
        except np.linalg.LinAlgError:
            raise ValueError(f"{name} must be positive definite") from None
    elif np.linalg.eigvalsh(matrix)[0] < -_SEMIDEFINITE_RTOL * scale:
        raise ValueError(f"{name} must be positive semidefinite")
    return matrix


def _bound(name: str, value: ArrayLike | None, n: int, default: float) -> NDArray[np.float64]:
    """Checked (n,) copy of a bound or cap, NaN-free but possibly infinite; ``default`` if None."""
    if value is None:
        return np.full(n, default)
    vector = _real_array(name, value)
    if vector.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {vector.shape}")
    if np.any(np.isnan(vector)):
        raise ValueError(f"{name} must not hold NaN")
    return vector


def _read_only(array: NDArray[_Scalar]) -> NDArray[_Scalar]:
    """A view of ``array`` that the caller cannot write through."""
    view = array.view()
    view.flags.writeable = False
    return view


class GaussianFilter:
    """Argument checks, buffers and properties shared by the three filters; not for direct use.

    A subclass implements :meth:`_point_count`, :meth:`_correct` and :meth:`_kernel_work`,
    names its compiled ``_predict_kernel`` and ``_redraw_kernel`` and its ``_kernel_kind``,
    and sets ``_point_parameter`` (the points' scale, or the EKF's difference step) for
    them; after ``super().__init__`` it allocates its own buffers and calls ``_redraw``, so
    that ``points`` are valid before the first ``predict``. See
    :class:`~mu_can.filters.CubatureKalmanFilter` for the shared interface.
    """

    _predict_kernel: Callable[..., int]
    _redraw_kernel: Callable[..., int]
    _point_parameter: float
    _kernel_kind: int

    def __init__(
        self,
        x0: ArrayLike,
        P0: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        lower: ArrayLike | None,
        upper: ArrayLike | None,
        variance_cap: ArrayLike | None,
    ) -> None:
        x = _state_vector("x0", x0)
        n = x.size
        lower_bound = _bound("lower", lower, n, -np.inf)
        upper_bound = _bound("upper", upper, n, np.inf)
        if np.any(lower_bound > upper_bound):
            raise ValueError("lower must not exceed upper")
        if np.any((x < lower_bound) | (x > upper_bound)):
            raise ValueError("x0 must lie within [lower, upper]")
        cap = _bound("variance_cap", variance_cap, n, np.inf)
        if np.any(cap <= 0.0):
            raise ValueError("variance_cap must be positive")
        r = _covariance("R", R, None, definite=True)
        m = r.shape[0]

        self.n_states = n
        self.n_measurements = m
        self.n_points = self._point_count(n)
        self._x = x
        self._P = _covariance("P0", P0, n, definite=True)
        self._Q = _covariance("Q", Q, n, definite=False)
        self._R = r
        self._bounds = np.stack([lower_bound, upper_bound])
        self._variance_cap = cap
        self._at_bound = np.zeros(n, dtype=np.bool_)
        self._zero_dx = np.zeros(n)
        # Lower Cholesky factor of P, written by every factorisation of P.
        self._factor = np.zeros((n, n))
        self._points = np.zeros((self.n_points, n))
        # Measurement work: rows y_hat / innovation / whitened innovation, slices Pyy / its
        # factor, the transposed cross covariance and the transposed gain.
        self._vectors = np.zeros((3, m))
        self._matrices = np.zeros((2, m, m))
        self._pxy_t = np.zeros((m, n))
        self._gain_t = np.zeros((m, n))
        # Shapes the hot path compares against, built once.
        self._dx_shape = (n,)
        self._z_shape = (m,)
        self._y_shape = (self.n_points, m)

        self.nis = float("nan")
        self.covariance_repairs = 0

        self._x_view = _read_only(self._x)
        self._P_view = _read_only(self._P)
        self._points_view = _read_only(self._points)
        self._at_bound_view = _read_only(self._at_bound)
        self._innovation_view = _read_only(self._vectors[ROW_INNOVATION])
        self._predicted_view = _read_only(self._vectors[ROW_PREDICTED])
        self._pyy_view = _read_only(self._matrices[SLICE_PYY])
        self._pyy_factor_view = _read_only(self._matrices[SLICE_PYY_FACTOR])
        self._gain_view = _read_only(self._gain_t.T)
        self._lower_view = _read_only(self._bounds[0])
        self._upper_view = _read_only(self._bounds[1])
        self._cap_view = _read_only(self._variance_cap)

    def _point_count(self, n: int) -> int:
        """Number of points the filter asks h at, for n states."""
        raise NotImplementedError

    def _redraw(self) -> None:
        """Write ``points`` for the current mean and covariance."""
        status = self._redraw_kernel(
            self._x, self._P, self._factor, self._point_parameter, self._points
        )
        self._account(status, "P")

    def predict(self, dx: NDArray[np.float64] | None = None) -> None:
        """Time update ``x += dx``, ``P += Q``, projection, variance cap; redraws ``points``.

        Parameters
        ----------
        dx : (n,) float64 array, optional
            Known drift of the random walk over the step; zero if None.

        Raises
        ------
        ValueError
            If ``dx`` has the wrong shape, or ``dx`` or ``Q`` is not finite (state unchanged).
        numpy.linalg.LinAlgError
            If the predicted P cannot be made positive definite.
        """
        dx = self._check_dx(dx)
        status = self._predict_kernel(
            self._x,
            self._P,
            self._Q,
            dx,
            self._variance_cap,
            self._bounds,
            self._at_bound,
            self._factor,
            self._point_parameter,
            self._points,
        )
        self.account_predict(status)

    def account_predict(self, status: int) -> None:
        """Take the status of a time update run through :func:`mu_can.filters.compiled.predict`
        as :meth:`predict` takes its own: count repairs, or raise as it would."""
        if status:
            self._account(status, "dx and Q")

    def update(self, z: NDArray[np.float64], Y: NDArray[np.float64]) -> None:
        """Measurement update with ``Y[i] = h(points[i])``, projection onto the bounds.

        Sets ``x``, ``P``, ``innovation``, ``nis``, ``at_bound``, and redraws ``points`` for
        the updated state, so that a second update before the next predict is a correct
        sequential update.

        Parameters
        ----------
        z : (m,) float64 array
            Measurement.
        Y : (n_points, m) float64 array
            The measurement model evaluated at each row of ``points``.

        Raises
        ------
        ValueError
            If ``z`` or ``Y`` has the wrong shape, or ``z``, ``Y`` or ``R`` is not finite
            (state unchanged).
        numpy.linalg.LinAlgError
            If Pyy or the updated P cannot be made positive definite.
        """
        self._check_measurement(z, Y)
        self.account_update(*self._correct(z, Y))

    def account_update(self, nis: float, status: int) -> None:
        """Take the result of a measurement update run through
        :func:`mu_can.filters.compiled.update` as :meth:`update` takes its own: count
        repairs and keep ``nis``, or raise as it would."""
        if status:
            self._account(status, "z, Y and R")
        self.nis = nis

    def _correct(self, z: NDArray[np.float64], Y: NDArray[np.float64]) -> tuple[float, int]:
        """Run the compiled update kernel; ``(nis, status)`` as the kernels return them."""
        raise NotImplementedError

    @property
    def kernel_state(self) -> tuple[int | float | NDArray[np.float64] | NDArray[np.bool_], ...]:
        """The kind of points, their parameter and the filter's own buffers, in the order of
        :data:`mu_can.filters.compiled.KERNEL_STATE_FIELDS`: what a compiled caller passes to
        :func:`~mu_can.filters.compiled.predict` and :func:`~mu_can.filters.compiled.update`.
        The buffers are written in place; passing them to anything else voids the checks
        of :meth:`predict` and :meth:`update`."""
        return (self._kernel_kind, self._point_parameter, self._x, self._P, self._Q, self._R,
                self._variance_cap, self._bounds, self._at_bound, self._factor, self._points,
                self._vectors, self._matrices, self._pxy_t, self._gain_t, *self._kernel_work())

    def _kernel_work(self) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                    NDArray[np.float64]]:
        """The kind's own buffers: weights (2, n_points), jacobian (m, n), square (2, n, n);
        empty where the kind has none."""
        raise NotImplementedError

    def _check_dx(self, dx: NDArray[np.float64] | None) -> NDArray[np.float64]:
        """``dx``, or the zero drift if None; ValueError unless an (n,) array."""
        if dx is None:
            return self._zero_dx
        if not isinstance(dx, np.ndarray) or dx.shape != self._dx_shape:
            raise ValueError(f"dx must be a numpy array of shape {self._dx_shape}")
        return dx

    def _check_measurement(self, z: NDArray[np.float64], Y: NDArray[np.float64]) -> None:
        """ValueError unless ``z`` is an (m,) and ``Y`` an (n_points, m) array."""
        if not isinstance(z, np.ndarray) or z.shape != self._z_shape:
            raise ValueError(f"z must be a numpy array of shape {self._z_shape}")
        if not isinstance(Y, np.ndarray) or Y.shape != self._y_shape:
            raise ValueError(f"Y must be a numpy array of shape {self._y_shape}")

    def _account(self, status: int, inputs: str) -> None:
        """Count the covariance repairs a kernel reports, or raise on its failure status."""
        if status == STATUS_NON_FINITE:
            raise ValueError(f"{inputs} must be finite; the filter state is unchanged")
        if status == STATUS_NOT_PD:
            raise np.linalg.LinAlgError(
                "covariance not positive definite even after the largest jitter; "
                "the filter state is invalid"
            )
        self.covariance_repairs += status

    @property
    def x(self) -> NDArray[np.float64]:
        """(n,) state mean, read-only view; assign a new (n,) array to reset it."""
        return self._x_view

    @x.setter
    def x(self, value: ArrayLike) -> None:
        x = _state_vector("x", value, self.n_states)
        if np.any((x < self._bounds[0]) | (x > self._bounds[1])):
            raise ValueError("x must lie within [lower, upper]")
        self._x[:] = x
        self._redraw()

    @property
    def P(self) -> NDArray[np.float64]:
        """(n, n) state covariance, read-only view; assign a new SPD array to reset it."""
        return self._P_view

    @P.setter
    def P(self, value: ArrayLike) -> None:
        self._P[:, :] = _covariance("P", value, self.n_states, definite=True)
        self._redraw()

    @property
    def Q(self) -> NDArray[np.float64]:
        """(n, n) process noise covariance; may be written in place between steps."""
        return self._Q

    @Q.setter
    def Q(self, value: ArrayLike) -> None:
        self._Q[:, :] = _covariance("Q", value, self.n_states, definite=False)

    @property
    def R(self) -> NDArray[np.float64]:
        """(m, m) measurement noise covariance; may be written in place between steps."""
        return self._R

    @R.setter
    def R(self, value: ArrayLike) -> None:
        self._R[:, :] = _covariance("R", value, self.n_measurements, definite=True)

    @property
    def points(self) -> NDArray[np.float64]:
        """(n_points, n) points of the current (x, P) at which the caller evaluates h."""
        return self._points_view

    @property
    def at_bound(self) -> NDArray[np.bool_]:
        """(n,) which components of x the last predict or update clipped onto a bound."""
        return self._at_bound_view

    @property
    def innovation(self) -> NDArray[np.float64]:
        """(m,) innovation ``z - y_hat`` of the last update."""
        return self._innovation_view

    @property
    def predicted_measurement(self) -> NDArray[np.float64]:
        """(m,) predicted measurement ``y_hat`` of the last update."""
        return self._predicted_view

    @property
    def innovation_covariance(self) -> NDArray[np.float64]:
        """(m, m) innovation covariance Pyy of the last update, R included."""
        return self._pyy_view

    @property
    def innovation_covariance_factor(self) -> NDArray[np.float64]:
        """(m, m) lower Cholesky factor of Pyy the last update solved with."""
        return self._pyy_factor_view

    @property
    def gain(self) -> NDArray[np.float64]:
        """(n, m) Kalman gain K of the last update."""
        return self._gain_view

    @property
    def lower(self) -> NDArray[np.float64]:
        """(n,) lower bounds of x (-inf where unbounded)."""
        return self._lower_view

    @property
    def upper(self) -> NDArray[np.float64]:
        """(n,) upper bounds of x (+inf where unbounded)."""
        return self._upper_view

    @property
    def variance_cap(self) -> NDArray[np.float64]:
        """(n,) caps of the predicted variances (+inf where uncapped)."""
        return self._cap_view
