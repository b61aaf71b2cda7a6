"""The axle and road levels, the floor mu_in_use and its projection, and excitation judged at a
reference a falling estimate cannot pull down."""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest

from mu_can.cli.main import main
from mu_can.config import load_config
from mu_can.estimator import EstimatorSettings, MuEstimator, Signal
from mu_can.estimator.excitation import assess_update
from mu_can.estimator.floor import (
    ACCEL_NOISE_MPS2,
    MIN_FRAME_RATE_HZ,
    NOISE_SIGMAS,
    SCALE_MARGIN,
    TIME_CONSTANT_S,
    hold_above_floor,
    initial_floor_state,
    mu_in_use,
)
from mu_can.estimator.levels import L_MU_IN_USE, L_SIZE, axle_weights, write_levels
from mu_can.estimator.multiple_model import MultipleModelEstimator
from mu_can.estimator.settings import pack_settings
from mu_can.estimator.status import NOT_EXCITED_ANY
from mu_can.evaluation.honesty import COLUMN_NAMES, read_level_table, read_level_truth
from mu_can.filters.projection import project_onto_halfspaces
from mu_can.loop.estimate_table import HEADER
from mu_can.loop.pipeline import Pipeline
from mu_can.loop.replay import Replayer
from mu_can.simulation import simulate
from mu_can.simulation.sensor_profile import SENSOR_PROFILES
from mu_can.simulation.vehicles import BENCH_VEHICLES, write_config
from mu_can.vehicle.parameters import (
    GRAVITY_MPS2,
    TyreParameters,
    VehicleParameters,
    pack_parameters,
)
from tests.oracles.projection import project
from tests.own_model_drive import drive, sine_steer

INTERFACE_COLUMNS = ("t,mu_fl,mu_fr,mu_rl,mu_rr,std_fl,std_fr,std_rl,std_rr,status,"
                     "mu_front,mu_rear,mu_road,std_front,std_rear,std_road,mu_in_use")


class _Rows:
    """A step sink that keeps every step's wheels, stds, status and levels."""

    def __init__(self) -> None:
        self.mu: list[np.ndarray] = []
        self.std: list[np.ndarray] = []
        self.status: list[int] = []
        self.levels: list[np.ndarray] = []

    def write(self, t_ns, mu, std, status, levels) -> None:
        self.mu.append(mu.copy())
        self.std.append(std.copy())
        self.status.append(status)
        self.levels.append(levels.copy())


def _replay(simulation) -> _Rows:
    rows = _Rows()
    Replayer(Pipeline(load_config(None)), rows).feed(simulation.frames)
    return rows


def _random_covariance(rng: np.random.Generator, n: int) -> np.ndarray:
    root = rng.normal(size=(n, n)) * 0.1
    return root @ root.T + np.eye(n) * 1e-3


def test_levels_are_the_means_with_the_std_of_fully_correlated_wheels() -> None:
    rng = np.random.default_rng(7)
    x = np.array([0.9, 0.7, 0.5, 0.6, 0.1, 0.02])
    covariance = _random_covariance(rng, 6)
    load = np.array([0.3, 0.2, 0.25, 0.25])
    levels = np.zeros(L_SIZE)
    sigma = np.sqrt(np.diagonal(covariance)[:4])
    write_levels(x, sigma, load, 0.31, axle_weights(), levels)
    front, rear = np.array([0.5, 0.5, 0, 0]), np.array([0, 0, 0.5, 0.5])
    np.testing.assert_allclose(levels[:3], [0.8, 0.55, load @ x[:4]], rtol=1e-14)
    np.testing.assert_allclose(levels[3:6], [front @ sigma, rear @ sigma, load @ sigma],
                               rtol=1e-14)
    assert levels[L_MU_IN_USE] == 0.31
    # never below what P's own correlation gives
    p = covariance[:4, :4]
    for w, std in zip((front, rear, load), levels[3:6], strict=True):
        assert std >= math.sqrt(w @ p @ w)
    # fully correlated wheels: P's std and the bound agree
    together = np.full((6, 6), 0.04)
    assert all(math.sqrt(w @ together[:4, :4] @ w) == pytest.approx(0.2, rel=1e-12)
               for w in (front, rear, load))
    write_levels(x, np.sqrt(np.diagonal(together)[:4]), load, 0.0, axle_weights(), levels)
    np.testing.assert_allclose(levels[3:6], 0.2, rtol=1e-12)


def test_the_prior_levels_of_an_estimator() -> None:
    e = MuEstimator(VehicleParameters(), TyreParameters(), EstimatorSettings(model="exact"))
    s = EstimatorSettings()
    # independent wheels +-0.25 say nothing of a bias common to them: every level +-0.25
    np.testing.assert_allclose(e.levels[:3], s.mu_initial)
    np.testing.assert_allclose(e.levels[3:6], s.mu_initial_std, rtol=1e-12)


def test_one_half_space_projection_is_the_closed_form() -> None:
    rng = np.random.default_rng(3)
    covariance = _random_covariance(rng, 7)
    x = np.array([0.3, 0.2, 0.35, 0.25, 0.0, 0.1, -0.1])
    w = np.zeros((1, 7))
    w[0, :4] = [0.3, 0.2, 0.28, 0.22]  # the road's load weights
    b = np.array([0.5])
    moved = x.copy()
    assert project_onto_halfspaces(moved, covariance, w, b, np.zeros(1))
    pw = covariance @ w[0]
    expected = x + pw * (b[0] - w[0] @ x) / (w[0] @ pw)
    np.testing.assert_allclose(moved, expected, rtol=1e-12, atol=1e-14)
    assert w[0] @ moved == pytest.approx(0.5, abs=1e-12)
    # satisfied already: nothing moves
    again = moved + np.r_[0.1, 0.1, 0.1, 0.1, 0, 0, 0]
    kept = again.copy()
    assert not project_onto_halfspaces(kept, covariance, w, b, np.zeros(1))
    assert np.array_equal(kept, again)


@pytest.mark.parametrize("seed", range(5))
def test_several_half_spaces_project_as_the_active_set_oracle(seed) -> None:
    rng = np.random.default_rng(seed)
    covariance = _random_covariance(rng, 6)
    x = rng.uniform(0.1, 0.9, size=6)
    rows = np.zeros((4, 6))
    rows[:, :4] = np.eye(4)
    floors = np.full(4, 0.6)
    moved = x.copy()
    project_onto_halfspaces(moved, covariance, rows, floors, np.zeros(4))
    np.testing.assert_allclose(moved, project(x, covariance, rows, floors), atol=1e-9)
    assert np.all(moved[:4] >= 0.6 - 1e-9)


def test_the_floor_of_a_steady_circle() -> None:
    # a steady circle at a_y = 6 m/s^2: the floor is a_y / g less what the sensor may add
    settings = EstimatorSettings()
    c = pack_settings(settings, 100.0, "front")
    p = pack_parameters(VehicleParameters(), TyreParameters())
    signals = np.full(len(Signal), np.nan)
    signals[Signal.ACCEL_X] = 0.0
    signals[Signal.ACCEL_Y] = 6.0
    state = initial_floor_state()
    weights = np.zeros(4)
    for _ in range(2000):
        floor = mu_in_use(c, p, signals, True, state, weights)
    gain = 1.0 - math.exp(-1.0 / (TIME_CONSTANT_S * MIN_FRAME_RATE_HZ))
    noise = NOISE_SIGMAS * math.sqrt(2.0) * ACCEL_NOISE_MPS2 * math.sqrt(gain / (2.0 - gain))
    offset = math.hypot(0.15 + GRAVITY_MPS2 * math.sin(math.radians(1.5)) + 0.4,
                        0.15 + GRAVITY_MPS2 * math.sin(math.radians(1.5)))
    expected = (6.0 * (1.0 - SCALE_MARGIN) - offset - noise) / GRAVITY_MPS2
    assert floor == pytest.approx(expected, rel=1e-9)
    assert 0.4 < floor < 6.0 / GRAVITY_MPS2
    # a left turn loads the right wheels; the weights are the loads' shares
    assert weights.sum() == pytest.approx(1.0) and weights[1] > weights[0]
    # a missing input or an untrusted step: no floor
    assert mu_in_use(c, p, signals, False, state, weights) == 0.0
    signals[Signal.ACCEL_Y] = np.nan
    assert mu_in_use(c, p, signals, True, state, weights) == 0.0


def test_holding_above_the_floor_moves_only_a_violating_estimate() -> None:
    covariance = np.eye(6) * 0.01 + 0.005
    bounds = np.array([[0.05] * 4 + [-np.inf] * 2, [1.3] * 4 + [np.inf] * 2])
    rows = np.zeros((4, 6))
    rows[:, :4] = np.eye(4)
    x = np.array([0.7, 0.4, 0.8, 0.9, 0.0, 0.0])
    held = x.copy()
    assert not hold_above_floor(0.3, held, covariance, bounds, rows, np.zeros(4), np.zeros(4))
    assert np.array_equal(held, x)
    assert hold_above_floor(0.5, held, covariance, bounds, rows, np.zeros(4), np.zeros(4))
    assert held[1] == pytest.approx(0.5) and np.all(held[:4] >= 0.5)
    # correlated wheels rise with the one held
    assert np.all(held[[0, 2, 3]] > x[[0, 2, 3]])
    # a floor above the bound holds at the bound
    assert hold_above_floor(2.0, held, covariance, bounds, rows, np.zeros(4), np.zeros(4))
    assert np.all(held[:4] == 1.3)


# the floor's margins (sensor offset, tilt, drag, noise) take some 0.13 g off: on the wet
# road's limit it bites less than on the dry one's
@pytest.mark.parametrize("scenario,truth,bites", [("paper_dry", 0.9, 0.45),
                                                  ("paper_rain", 0.3, 0.03)])
def test_no_estimate_sits_below_the_floor_near_the_limit(scenario, truth, bites) -> None:
    rows = _replay(simulate(scenario, seed=2, profile=SENSOR_PROFILES["production"]))
    mu = np.array(rows.mu)
    levels = np.array(rows.levels)
    floor = levels[:, L_MU_IN_USE]
    assert floor.max() > bites  # the drive uses its tyres: the floor bites
    assert floor.max() <= truth  # and it is a floor, never above the road's friction
    assert np.all(mu >= floor[:, None] - 1e-9)
    assert np.all(levels[:, :3] >= floor[:, None] - 1e-9)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_cruise_stays_at_the_prior_and_says_not_excited(seed) -> None:
    # production sensors but for the wheel radii, whose calibration is not this test's
    profile = dataclasses.replace(SENSOR_PROFILES["production"], wheel_radius_error=(0.0,) * 4)
    rows = _replay(simulate("cruise", 20.0, seed=seed, profile=profile))
    last_mu, last_std, levels = rows.mu[-1], rows.std[-1], rows.levels[-1]
    assert np.all(last_mu + 2.0 * last_std >= 0.6)
    assert np.all(levels[:3] + 2.0 * levels[3:6] >= 0.6)
    assert rows.status[-1] & NOT_EXCITED_ANY == NOT_EXCITED_ANY


def test_a_falling_estimate_does_not_flip_not_excited_off() -> None:
    # a gentle slalom (some 0.25 g): at the prior the tyres are far from their limit; on the
    # own model's nominal radii, never driving straight, without the calibration, whose prior
    # uncertainty would stay in every slip and keep the tyres from ever looking excited, and
    # on its steering, which gives way to no force
    e = MuEstimator(VehicleParameters(), TyreParameters(),
                    EstimatorSettings(method="ekf", model="exact", wheel_radius_std=0.0,
                                      steer_compliance_std_deg_per_kn=0.0))
    for t_ns, signals, _ in drive(np.full(4, 0.8), 3.0, sine_steer(0.03, 0.5)):
        e.step(t_ns, signals)
    assert e.status & NOT_EXCITED_ANY == NOT_EXCITED_ANY
    # then let the estimate fall, sure of itself, within a second, at the same inputs
    x = e.filter.x.copy()
    covariance = e.filter.P * 0.01
    reference = e._excitation_reference.copy()
    start = reference.copy()
    work = (np.zeros(x.size), np.zeros((3, 4)), np.zeros(4))
    flipped_at_estimate = False
    for mu in np.linspace(0.8, 0.1, 100):
        x[:4] = mu
        held = assess_update(x, covariance, e.filter.at_bound, e._p, e._u, e._c, e.filter.R,
                             *work, reference)
        assert held & NOT_EXCITED_ANY == NOT_EXCITED_ANY, mu
        # judged at the estimate's own upper side (a reference that follows it at once),
        # the same tyres would look excited: the estimate would vouch for itself
        at_estimate = assess_update(x, covariance, e.filter.at_bound, e._p, e._u, e._c,
                                    e.filter.R, *work, np.zeros(4))
        flipped_at_estimate |= at_estimate & NOT_EXCITED_ANY != NOT_EXCITED_ANY
    assert flipped_at_estimate
    assert np.all(reference >= start - 0.1 * 1.01)  # fell by at most its decay over 1 s


def test_model_auto_mixes_the_levels_as_the_wheels() -> None:
    e = MultipleModelEstimator(VehicleParameters(), TyreParameters(),
                               EstimatorSettings(model="auto"))
    for t_ns, signals in _steps():
        e.step(t_ns, signals)
    q = e.normalised_probability
    a, b = e.exact.levels, e.normalised.levels
    assert 0.0 < q < 1.0
    mean = (1 - q) * a[:3] + q * b[:3]
    variance = ((1 - q) * (a[3:6] ** 2 + (a[:3] - mean) ** 2)
                + q * (b[3:6] ** 2 + (b[:3] - mean) ** 2))
    np.testing.assert_allclose(e.levels[:3], mean, rtol=1e-12)
    np.testing.assert_allclose(e.levels[3:6], np.sqrt(variance), rtol=1e-12)
    assert e.levels[L_MU_IN_USE] == a[L_MU_IN_USE] == b[L_MU_IN_USE] > 0.0


def _steps():
    for t_ns, signals, _ in drive(np.full(4, 0.6), 4.0, sine_steer(0.06, 0.5)):
        yield t_ns, signals


def test_the_table_has_the_interface_columns_and_reads_back_by_name(tmp_path) -> None:
    log = tmp_path / "drive.log"
    assert main(["simulate", "--scenario", "paper_wet", "--duration", "6", "--out",
                 str(log)]) == 0
    table = tmp_path / "drive.csv"
    assert main(["replay", str(log), "--out", str(table)]) == 0
    assert HEADER == INTERFACE_COLUMNS
    with table.open(encoding="ascii") as stream:
        assert stream.readline().strip() == INTERFACE_COLUMNS
        stream.seek(0)
        rows = list(csv.DictReader(stream))
    assert len(rows) > 500
    for row in rows[::50]:
        v = {k: float(x) for k, x in row.items()}
        assert v["mu_front"] == pytest.approx((v["mu_fl"] + v["mu_fr"]) / 2, abs=1e-5)
        assert v["mu_rear"] == pytest.approx((v["mu_rl"] + v["mu_rr"]) / 2, abs=1e-5)
        wheels = [v[f"mu_{w}"] for w in ("fl", "fr", "rl", "rr")]
        assert min(wheels) - 1e-5 <= v["mu_road"] <= max(wheels) + 1e-5
        assert 0.0 < v["std_road"] <= max(v[f"std_{w}"] for w in ("fl", "fr", "rl", "rr"))
        assert v["mu_in_use"] <= min(wheels) + 1e-5
    assert max(float(r["mu_in_use"]) for r in rows) > 0.0


def test_braking_on_a_split_road_the_road_s_std_covers_the_mean_of_its_sides(tmp_path) -> None:
    # a spec-sheet config (no tyre data, stiffnesses +30/-30 % off) on a Magic Formula tyre:
    # every wheel within its own 2 std, but all biased alike; on P's correlation alone the
    # road lay up to 2.9 std below the truth, 0.41 +- 0.06 on a road of 0.6, while braking
    log = tmp_path / "split.log"
    assert main(["simulate", "--scenario", "split_mu", "--vehicle", "sedan", "--tyre",
                 "summer_touring", "--sensors", "ideal", "--friction-scaling", "peak",
                 "--seed", "0", "--out", str(log)]) == 0
    config = write_config(BENCH_VEHICLES["sedan"], tmp_path / "spec.yaml", None, (0.3, -0.3))
    table = tmp_path / "split.csv"
    assert main(["replay", str(log), "--config", str(config), "--out", str(table)]) == 0
    estimate = read_level_table(table)
    truth = read_level_truth(tmp_path / "split.truth.csv", estimate.t)
    road = COLUMN_NAMES.index("road")
    braking = truth.in_use[:, road] > 0.2
    assert braking.mean() > 0.3
    error = estimate.mu[:, road] - truth.mu[:, road]
    assert np.all(np.abs(error[braking]) <= 2.0 * estimate.std[braking, road])
