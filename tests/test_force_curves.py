"""Tabulated tyre force curves: interpolation, the forces built on them, and the rig sweep."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline

from mu_can.simulation.tyre import (
    FrictionScaling,
    MagicFormulaTyre,
    rig_force_curves,
    tyre_forces_array,
)
from mu_can.vehicle.force_curves import (
    CURVE_SIZE,
    MAX_KNOTS,
    check_curve,
    curve_forces,
    curve_value,
    pack_curve,
)

BENCH_TYRE = MagicFormulaTyre()
LONGITUDINAL, LATERAL = rig_force_curves(BENCH_TYRE)
CX = BENCH_TYRE.longitudinal_stiffness_per_load
CY = BENCH_TYRE.cornering_stiffness_per_load
PACKED_X, PACKED_Y = pack_curve(LONGITUDINAL), pack_curve(LATERAL)
CURVES = np.concatenate((PACKED_X, PACKED_Y))  # as the vehicle's parameters hold them


def spline_of(points, packed):
    """scipy's cubic Hermite through the same knots and slopes: the oracle of curve_value."""
    n = int(packed[0])
    d = packed[1 : 1 + n]
    g = packed[1 + MAX_KNOTS + 1 : 1 + MAX_KNOTS + 1 + n]
    slopes = packed[1 + 2 * (MAX_KNOTS + 1) : 1 + 2 * (MAX_KNOTS + 1) + n]
    np.testing.assert_array_equal(d[1:], [p[0] for p in points])
    return CubicHermiteSpline(d, g, slopes)


@st.composite
def saturating_curves(draw):
    """Random curves a tyre could have: rising below the demand line to a peak of 1 at a
    demand of 1.2-4, then falling to a sliding value."""
    peak = draw(st.floats(1.2, 4.0))
    sliding = draw(st.floats(0.5, 1.0))
    n_rise = draw(st.integers(1, 8))
    n_fall = draw(st.integers(0, 8))
    gaps = np.array(draw(st.lists(st.floats(0.1, 1.0), min_size=n_rise + 1,
                                  max_size=n_rise + 1)))
    rise = np.cumsum(gaps)[:-1] / gaps.sum() * peak
    values = [min(d, math.sin(math.pi / 2 * d / peak)) for d in rise]
    fall = peak + np.cumsum(draw(st.lists(st.floats(0.2, 3.0), min_size=n_fall,
                                          max_size=n_fall)))
    fall_values = [sliding + (1.0 - sliding) * math.exp(-(d - peak)) for d in fall]
    points = [*zip(rise, values, strict=True), (peak, 1.0), *zip(fall, fall_values, strict=True)]
    return tuple((float(d), float(g)) for d, g in points)


def test_rig_curves_are_valid_and_peak_at_one():
    for curve in (LONGITUDINAL, LATERAL):
        assert check_curve(curve) is None
        assert max(g for _, g in curve) == pytest.approx(1.0, abs=1e-6)
        assert all(g <= d for d, g in curve)


@settings(max_examples=100)
@given(saturating_curves(), st.lists(st.floats(0.0, 20.0), min_size=1, max_size=20))
def test_curve_value_matches_a_cubic_hermite_oracle(points, demands):
    packed = pack_curve(points)
    padded = np.concatenate((np.full(7, np.nan), packed, np.full(3, np.nan)))
    oracle = spline_of(points, packed)
    last = points[-1][0]
    for d in demands:
        value, slope = curve_value(packed, 0, d)
        # read where it starts within a larger array, as the kernels read the parameters
        assert curve_value(padded, 7, d) == (value, slope)
        if d >= last:  # beyond the last knot: sliding, flat
            assert (value, slope) == (points[-1][1], 0.0)
        else:
            assert value == pytest.approx(float(oracle(d)), abs=1e-12)
            assert slope == pytest.approx(float(oracle(d, 1)), abs=1e-9)


@settings(max_examples=100)
@given(saturating_curves())
def test_curve_never_overshoots_its_knots(points):
    # monotone Hermite: between two knots the curve stays between their values, so the
    # peak of the table is the peak of the curve and mu keeps its meaning
    packed = pack_curve(points)
    knots = [(0.0, 0.0), *points]
    for (d0, g0), (d1, g1) in zip(knots, knots[1:], strict=False):
        for t in np.linspace(0.0, 1.0, 17)[1:-1]:
            value, _ = curve_value(packed, 0, d0 + t * (d1 - d0))
            assert min(g0, g1) - 1e-12 <= value <= max(g0, g1) + 1e-12


def test_curve_starts_with_the_slip_stiffness():
    for packed in (PACKED_X, PACKED_Y):
        value, slope = curve_value(packed, 0, 0.0)
        assert value == 0.0 and slope == 1.0


@pytest.mark.parametrize("points, message", [
    (((1.0, 1.0),), "needs 2"),
    (((0.5, 0.5), (0.4, 1.0)), "increasing"),
    (((0.5, 0.6), (2.0, 1.0)), "at most its demand"),
    (((0.5, 0.5), (2.0, 0.9)), "must be 1"),
    (((0.5, float("nan")), (2.0, 1.0)), "finite"),
])
def test_check_curve_names_the_problem(points, message):
    assert message in check_curve(points)
    with pytest.raises(ValueError, match=message):
        pack_curve(points)


# --- forces on the curves ---------------------------------------------------------------


@pytest.mark.parametrize("mu", [0.3, 0.6, 0.9])
def test_pure_slip_follows_the_bench_tyre_at_nominal_load(mu):
    # the table is the tyre's own sweep: in peak scaling it reproduces the Magic Formula at
    # every mu, in both directions, to a small share of the peak (interpolation only)
    fz = BENCH_TYRE.nominal_load_n
    alphas = np.linspace(0.0, 0.3, 61)
    kappas = np.linspace(-0.6, 0.6, 121)
    _, fy_bench = tyre_forces_array(0.0, alphas, fz, mu, FrictionScaling.PEAK, BENCH_TYRE)
    fx_bench, _ = tyre_forces_array(kappas, 0.0, fz, mu, FrictionScaling.PEAK, BENCH_TYRE)
    for alpha, expected in zip(alphas, fy_bench, strict=True):
        _, fy, _, _ = curve_forces(mu, fz, alpha, 0.0, CX, CY, CURVES, 0, CURVE_SIZE, False)
        assert fy == pytest.approx(expected, abs=0.01 * mu * fz)
    for kappa_iso, expected in zip(kappas, fx_bench, strict=True):
        bounded = kappa_iso / (1.0 + kappa_iso) if kappa_iso > 0 else kappa_iso
        fx, _, _, _ = curve_forces(mu, fz, 0.0, bounded, CX, CY, CURVES, 0, CURVE_SIZE, False)
        assert fx == pytest.approx(expected, abs=0.01 * mu * fz)


tyre_state = st.tuples(
    st.floats(0.0, 1.4),  # mu
    st.floats(500.0, 9000.0),  # F_z
    st.floats(-0.4, 0.4),  # alpha
    st.floats(-0.99, 0.99),  # bounded slip ratio
)


@settings(max_examples=300)
@given(tyre_state)
def test_curve_forces_never_exceed_the_friction_circle(state):
    mu, fz, alpha, kappa = state
    fx, fy, _, _ = curve_forces(mu, fz, alpha, kappa, CX, CY, CURVES, 0, CURVE_SIZE, False)
    assert math.hypot(fx, fy) <= mu * fz * (1.0 + 1e-9)
    fx_n, fy_n, _, _ = curve_forces(mu, fz, alpha, kappa, CX, CY, CURVES, 0, CURVE_SIZE, True)
    assert math.hypot(fx_n, fy_n) <= mu * fz * (1.0 + 1e-9)


@settings(max_examples=200)
@given(tyre_state)
def test_curve_forces_keep_the_signs_of_the_slips(state):
    mu, fz, alpha, kappa = state
    fx, fy, _, _ = curve_forces(mu, fz, alpha, kappa, CX, CY, CURVES, 0, CURVE_SIZE, False)
    assert fx * kappa >= 0.0 and fy * alpha >= 0.0
    mirrored = curve_forces(mu, fz, -alpha, kappa, CX, CY, CURVES, 0, CURVE_SIZE, False)
    assert mirrored[0] == pytest.approx(fx) and mirrored[1] == pytest.approx(-fy)


def test_curve_forces_are_linear_in_the_slips_near_zero():
    fz = 4000.0
    fx, fy, dfx, dfy = curve_forces(0.9, fz, 1e-5, 1e-5, CX, CY, CURVES, 0, CURVE_SIZE, False)
    assert fx == pytest.approx(CX * 1e-5 * fz, rel=1e-4)
    assert fy == pytest.approx(CY * math.tan(1e-5) * fz, rel=1e-4)
    assert abs(dfx) < 1e-3 * abs(fx) and abs(dfy) < 1e-3 * abs(fy)


@settings(max_examples=200)
@given(st.floats(0.1, 1.3), st.floats(-0.3, 0.3), st.floats(-0.9, 0.9), st.booleans())
def test_curve_mu_derivative_matches_finite_differences(mu, alpha, kappa, normalised):
    fz, h = 4000.0, 1e-6
    _, _, dfx, dfy = curve_forces(mu, fz, alpha, kappa, CX, CY, CURVES, 0, CURVE_SIZE, normalised)
    up = curve_forces(mu + h, fz, alpha, kappa, CX, CY, CURVES, 0, CURVE_SIZE, normalised)
    down = curve_forces(mu - h, fz, alpha, kappa, CX, CY, CURVES, 0, CURVE_SIZE, normalised)
    scale = mu * fz
    # the flat continuation beyond the last knot leaves a kink: one-sided slopes differ there
    assert dfx == pytest.approx((up[0] - down[0]) / (2 * h), abs=1e-4 * scale)
    assert dfy == pytest.approx((up[1] - down[1]) / (2 * h), abs=1e-4 * scale)


@settings(max_examples=100)
@given(st.floats(0.0, 1.4), st.floats(-0.3, 0.3), st.floats(-0.9, 0.9))
def test_normalised_curve_form_scales_linearly_with_mu(mu, alpha, kappa):
    fx, fy, _, _ = curve_forces(mu, 4000.0, alpha, kappa, CX, CY, CURVES, 0, CURVE_SIZE, True)
    fx1, fy1, _, _ = curve_forces(1.0, 4000.0, alpha, kappa, CX, CY, CURVES, 0, CURVE_SIZE, False)
    assert fx == pytest.approx(mu * fx1, abs=1e-9) and fy == pytest.approx(mu * fy1, abs=1e-9)
