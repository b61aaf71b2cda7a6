"""The bench's named scenarios: road friction per wheel, and what the driver does.

Each scenario is a function of the plant's time grid, so ``--duration`` stretches or cuts it:
manoeuvres of the ``paper_*`` family and ``mu_step`` scale with the duration, braking and lane
changes happen at fixed times (a shorter run cuts them off).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mu_can.simulation.driver import (
    DriverInputs,
    DriverPath,
    growing_sine,
    lane_change_path,
    pedal_pulses,
    straight_path,
)
from mu_can.vehicle.parameters import FL, FR, GRAVITY_MPS2, RL, RR, VehicleParameters

KPH = 1.0 / 3.6

# Steering demand of the growing sine, relative to the road-wheel angle at which a neutral car
# would reach mu g: slightly beyond, so the tyres reach their limit.
_LIMIT_DEMAND = 1.1
# Road-wheel steer frequency of the sine manoeuvres [Hz]: below the yaw resonance of a sedan.
_SINE_HZ = 0.4
# Pedal pulses of the sine manoeuvres, in shares of mu g [1] and of the duration.
_BRAKE_SHARE = 0.35
_THROTTLE_SHARE = 0.25
_PULSE_STARTS = (0.27, 0.47, 0.67, 0.84)
_PULSE_S = 1.5


@dataclass(frozen=True)
class ScenarioSetup:
    """Everything a scenario prescribes for one run.

    Attributes
    ----------
    inputs
        The driver's profiles, one value per plant step.
    mu
        ``(n, 4)`` friction coefficient under each wheel (FL FR RL RR) per step [1].
    speed_mps
        Initial speed, straight running [m/s].
    """

    inputs: DriverInputs
    mu: NDArray[np.float64]
    speed_mps: float


Builder = Callable[[NDArray[np.float64], VehicleParameters], ScenarioSetup]


@dataclass(frozen=True)
class Scenario:
    """A named scenario: a one-line description, a default duration [s] and its builder."""

    name: str
    description: str
    duration_s: float
    build: Builder


def _limit_sine(t_s: NDArray[np.float64], vehicle: VehicleParameters, mu_level: float,
                speed_mps: float, start_s: float, end_s: float) -> NDArray[np.float64]:
    """Road-wheel steer of a sine growing up to the limit of ``mu_level`` over the window."""
    # Neutral steady state: a_y = v^2 delta / l, so mu g needs delta = mu g l / v^2.
    limit_rad = mu_level * GRAVITY_MPS2 * vehicle.wheelbase_m / speed_mps**2
    return growing_sine(t_s, _SINE_HZ, 0.2 * _LIMIT_DEMAND * limit_rad,
                        _LIMIT_DEMAND * limit_rad, start_s, end_s)


def _manoeuvre_pulses(t_s: NDArray[np.float64], vehicle: VehicleParameters,
                      mu_at: Callable[[float], float]) -> NDArray[np.float64]:
    """Brake and throttle pulses of the sine manoeuvres, each sized by the friction
    ``mu_at(start)`` of the road it starts on."""
    duration_s = float(t_s[-1]) + (t_s[1] - t_s[0])
    weight_torque_nm = vehicle.mass_kg * GRAVITY_MPS2 * vehicle.wheel_radius_m
    pulses = []
    for k, share in enumerate(_PULSE_STARTS):
        start = share * duration_s
        level = -_BRAKE_SHARE if k % 2 == 0 else _THROTTLE_SHARE
        pulses.append((start, start + _PULSE_S, level * weight_torque_nm * mu_at(start)))
    return pedal_pulses(t_s, pulses)


def _sine_manoeuvre(t_s: NDArray[np.float64], vehicle: VehicleParameters, mu_level: float,
                    speed_mps: float) -> DriverInputs:
    """Growing sine steer up to the limit of ``mu_level``, with brake and throttle pulses."""
    duration_s = float(t_s[-1]) + (t_s[1] - t_s[0])
    steer = _limit_sine(t_s, vehicle, mu_level, speed_mps, 2.0, duration_s - 1.0)
    pulses = _manoeuvre_pulses(t_s, vehicle, lambda _: mu_level)
    return DriverInputs(np.full_like(t_s, speed_mps), steer, pulses)


def _uniform(t_s: NDArray[np.float64], mu: float) -> NDArray[np.float64]:
    return np.full((t_s.size, 4), mu)


def _paper(mu: float) -> Builder:
    def build(t_s: NDArray[np.float64], vehicle: VehicleParameters) -> ScenarioSetup:
        speed = 60.0 * KPH
        return ScenarioSetup(_sine_manoeuvre(t_s, vehicle, mu, speed), _uniform(t_s, mu), speed)

    return build


def _mu_step(t_s: NDArray[np.float64], vehicle: VehicleParameters) -> ScenarioSetup:
    speed = 60.0 * KPH
    dry, wet = 0.9, 0.5
    duration_s = float(t_s[-1]) + (t_s[1] - t_s[0])
    step_s = 0.5 * duration_s
    # The rear wheels reach the wet patch one wheelbase later.
    rear_s = step_s + vehicle.wheelbase_m / speed
    # A sine to the dry limit first, so that the estimate knows the dry road before the
    # step; straight over the step itself; then a sine to the wet limit only, so that the
    # car stays on the road.
    steer = (_limit_sine(t_s, vehicle, dry, speed, 2.0, step_s - 1.0)
             + _limit_sine(t_s, vehicle, wet, speed, rear_s + 1.0, duration_s - 1.0))
    pulses = _manoeuvre_pulses(t_s, vehicle, lambda start: dry if start < step_s else wet)
    mu = np.empty((t_s.size, 4))
    mu[:, [FL, FR]] = np.where(t_s < step_s, dry, wet)[:, None]
    mu[:, [RL, RR]] = np.where(t_s < rear_s, dry, wet)[:, None]
    return ScenarioSetup(DriverInputs(np.full_like(t_s, speed), steer, pulses), mu, speed)


def _braking(t_s: NDArray[np.float64], vehicle: VehicleParameters, speed_mps: float,
             start_s: float, decel_g: float, path: DriverPath | None) -> DriverInputs:
    """Hold ``speed_mps``, then brake from ``start_s`` to the end at ``decel_g`` demand."""
    torque_nm = -decel_g * vehicle.mass_kg * GRAVITY_MPS2 * vehicle.wheel_radius_m
    end_s = float(t_s[-1]) + 1.0  # beyond the end: the brake is never released
    pulses = pedal_pulses(t_s, [(start_s, end_s, torque_nm)])
    return DriverInputs(np.full_like(t_s, speed_mps), np.zeros_like(t_s), pulses, path)


def _split_mu(t_s: NDArray[np.float64], vehicle: VehicleParameters) -> ScenarioSetup:
    speed = 60.0 * KPH
    # The driver keeps the lane against the yaw moment of the uneven brake forces.
    path = straight_path(speed * float(t_s[-1]) + 100.0)
    inputs = _braking(t_s, vehicle, speed, 4.0, 0.45, path)
    mu = np.empty((t_s.size, 4))
    mu[:, [FL, RL]] = 0.9
    mu[:, [FR, RR]] = 0.3
    return ScenarioSetup(inputs, mu, speed)


def _ice_braking(t_s: NDArray[np.float64], vehicle: VehicleParameters) -> ScenarioSetup:
    speed = 40.0 * KPH
    # Demand beyond the front tyres' grip (the brake balance overloads them), within the rear's.
    return ScenarioSetup(_braking(t_s, vehicle, speed, 3.0, 0.10, None), _uniform(t_s, 0.1),
                         speed)


def _double_lane_change(t_s: NDArray[np.float64], vehicle: VehicleParameters) -> ScenarioSetup:
    speed = 80.0 * KPH
    length_m = speed * float(t_s[-1]) + 200.0
    # Two ISO 3888-1-like lane changes (3.5 m offset), 4 s and 12 s into the run.
    first = lane_change_path(4.0 * speed, 3.5, 25.0, 25.0, 25.0, length_m)
    second = lane_change_path(12.0 * speed, 3.5, 25.0, 25.0, 25.0, length_m)
    path = DriverPath(first.x0_m, first.dx_m, first.y_m + second.y_m)
    inputs = DriverInputs(np.full_like(t_s, speed), np.zeros_like(t_s),
                          np.full_like(t_s, math.nan), path)
    return ScenarioSetup(inputs, _uniform(t_s, 0.9), speed)


def _cruise(t_s: NDArray[np.float64], vehicle: VehicleParameters) -> ScenarioSetup:
    speed = 60.0 * KPH
    inputs = DriverInputs(np.full_like(t_s, speed), np.zeros_like(t_s),
                          np.full_like(t_s, math.nan))
    return ScenarioSetup(inputs, _uniform(t_s, 0.9), speed)


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("paper_dry", "mu 0.9, 60 km/h, growing sine steer to the limit, pedal pulses",
                 30.0, _paper(0.9)),
        Scenario("paper_wet", "mu 0.6, 60 km/h, growing sine steer to the limit, pedal pulses",
                 30.0, _paper(0.6)),
        Scenario("paper_rain", "mu 0.3, 60 km/h, growing sine steer to the limit, pedal pulses",
                 30.0, _paper(0.3)),
        Scenario("mu_step", "mu 0.9 to 0.5 halfway (rear wheels later), 60 km/h, sine steer "
                 "to the dry limit, straight over the step, then to the wet limit",
                 30.0, _mu_step),
        Scenario("split_mu", "left 0.9, right 0.3, straight braking from 60 km/h, lane keeping",
                 15.0, _split_mu),
        Scenario("ice_braking", "mu 0.1, braking from 40 km/h to a stop, front wheels lock",
                 25.0, _ice_braking),
        Scenario("double_lane_change", "mu 0.9, two ISO 3888-like lane changes at 80 km/h",
                 20.0, _double_lane_change),
        Scenario("cruise", "mu 0.9, straight at constant 60 km/h: mu not observable",
                 20.0, _cruise),
    )
}
"""Every scenario by name (the names ``mu-can simulate --scenario`` takes)."""


def get_scenario(name: str) -> Scenario:
    """Return the scenario called ``name``; KeyError with the known names if there is none."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise KeyError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}") from None
