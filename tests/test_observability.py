"""The Cramer-Rao bound and the estimator's measurement sensitivity it is built from."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mu_can.estimator import EstimatorSettings, MuEstimator
from mu_can.estimator.settings import TyreModelForm
from mu_can.estimator.status import NO_UPDATE
from mu_can.evaluation.observability import FisherInformation
from mu_can.vehicle.kernels import measure_points
from mu_can.vehicle.parameters import TyreParameters, VehicleParameters
from tests.own_model_drive import drive, sine_steer


def test_the_bound_of_repeated_measurements_is_the_prior_plus_their_information() -> None:
    info = FisherInformation(prior_std=0.25)
    # a_x sees wheel 0 with gain 1, a_y wheel 1 with gain 2; wheels 2 and 3 are not seen
    jacobian = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    covariance = np.diag([0.5, 2.0, 1.0])
    for _ in range(10):
        info.add(jacobian, covariance)
    prior = 1 / 0.25**2
    expected = [1 / math.sqrt(prior + 10 * 1 / 0.5), 1 / math.sqrt(prior + 10 * 4 / 2.0),
                0.25, 0.25]
    assert info.bound_std() == pytest.approx(expected, rel=1e-12)
    assert info.bound_mean_std() == pytest.approx(
        math.sqrt(sum(v**2 for v in expected)) / 4, rel=1e-12)
    info.restart()
    assert info.bound_std() == pytest.approx([0.25] * 4, rel=1e-12)


def test_a_common_measurement_bounds_the_mean_tighter_than_any_wheel() -> None:
    """One sensor seeing the sum of the four: the road's mu is known, each wheel is not."""
    info = FisherInformation(prior_std=0.25)
    for _ in range(1000):
        info.add(np.ones((1, 4)), np.eye(1))
    assert info.bound_mean_std() < 0.01
    assert np.all(info.bound_std() > 0.2)


def test_more_measurements_never_loosen_the_bound() -> None:
    rng = np.random.default_rng(7)
    info = FisherInformation(prior_std=0.25)
    previous = info.bound_std()
    for _ in range(50):
        info.add(rng.normal(size=(3, 4)), np.diag(rng.uniform(0.1, 2.0, 3)))
        bound = info.bound_std()
        assert np.all(bound <= previous * (1 + 1e-12))
        previous = bound


def test_a_non_positive_prior_is_refused() -> None:
    with pytest.raises(ValueError, match="prior_std"):
        FisherInformation(prior_std=0.0)


@pytest.mark.parametrize("model", ["exact", "normalised"])
def test_the_measurement_sensitivity_is_the_models_derivative_and_changes_nothing(
    model: TyreModelForm,
) -> None:
    vehicle, tyre = VehicleParameters(), TyreParameters()
    settings = EstimatorSettings(method="ekf", model=model)
    probed = MuEstimator(vehicle, tyre, settings)
    untouched = MuEstimator(vehicle, tyre, settings)
    truth = np.full(4, 0.5)
    jacobian = np.zeros((3, 4))
    checked = 0
    normalised = model == "normalised"
    for t_ns, signals, _ in drive(truth, 4.0, sine_steer(0.08, 0.5), normalised=normalised):
        status = probed.step(t_ns, signals)
        untouched.step(t_ns, signals)
        if status & NO_UPDATE:
            continue
        probed.measurement_sensitivity(truth, jacobian)
        if t_ns % 500_000_000 == 0:  # every half second: a central difference per wheel
            state = probed.filter.x.copy()
            for w in range(4):
                points = np.tile(state, (2, 1))
                points[:, :4] = truth
                points[0, w] += 1e-6
                points[1, w] -= 1e-6
                z = np.zeros((2, 3))
                measure_points(points, probed._p, probed._u, normalised,
                               probed.settings.vy_index, z)
                assert jacobian[:, w] == pytest.approx((z[0] - z[1]) / 2e-6, rel=1e-5,
                                                       abs=1e-6)
            checked += 1
    assert checked >= 5
    assert np.any(jacobian != 0.0)
    np.testing.assert_array_equal(probed.mu, untouched.mu)
    np.testing.assert_array_equal(probed.std, untouched.std)


def test_the_benchmark_reads_the_bounds_off_a_simulated_drive(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Through the bench, the pipeline and the replay: the sensors alone bound tighter than
    the model's error allowance, and the drive's end tighter than 3 s after excitation."""
    from benchmarks.observability import main, run_drive
    from mu_can.config import default_config_path

    reading = run_drive(("paper_wet", "similar", 0, default_config_path()))
    assert 0.0 < reading.settle_wheel_sensor < reading.settle_wheel_model
    assert 0.0 < reading.end_wheel_sensor < reading.end_wheel_model < reading.settle_wheel_model
    assert 0.0 < reading.end_road_sensor < reading.end_road_model < reading.end_wheel_model
    assert main(["--scenario", "paper_rain", "--scaling", "peak",
                 "--seeds", "1"]) == 0
    assert "paper_rain" in capsys.readouterr().out
