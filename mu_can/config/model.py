"""The validated configuration: what the pipeline builds its decoder, estimator and encoder from."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mu_can.config.schema import OUTPUT_MESSAGES
from mu_can.decoding.bindings import SignalBinding
from mu_can.decoding.decoder import SignalDecoder
from mu_can.decoding.e2e import E2ESettings
from mu_can.decoding.layout import Layout
from mu_can.encoding.encoder import EstimateEncoder
from mu_can.estimator import (
    EstimatorSettings,
    MuEstimator,
    MultipleModelEstimator,
    make_estimator,
)
from mu_can.vehicle.parameters import TyreParameters, VehicleParameters


def default_config_path() -> Path:
    """Return the packaged default configuration (the reference vehicle of ``dbc/``)."""
    return Path(__file__).parents[1] / "defaults" / "mu-can.yaml"


@dataclass(frozen=True)
class OutputSettings:
    """What is broadcast (the ``output:`` section).

    Parameters
    ----------
    enabled
        False: decode and estimate only, send nothing (listen-only on a vehicle bus).
    messages
        The output DBC's messages to send, in send order; a subset of ``MU_ESTIMATE``,
        ``MU_UNCERTAINTY``, ``MU_STATUS``.
    """

    enabled: bool = True
    messages: tuple[str, ...] = OUTPUT_MESSAGES


@dataclass(frozen=True, eq=False)
class Config:
    """A configuration checked as a whole against its DBC files; build the pipeline from it.

    Every value has been validated, every binding resolved: the ``make_*`` methods do not
    fail for configuration reasons.

    Parameters
    ----------
    path
        The configuration file read.
    dbc_paths
        The vehicle DBC files, resolved against the file's folder (the output DBC is implied).
    database
        All of them and the output DBC: their messages' layout.
    bus
        Keyword arguments of ``can.Bus``; empty: python-can's own configuration.
    rate_hz
        Estimator loop rate [Hz].
    vehicle, tyre
        The physical parameters.
    bindings
        One binding per configured input, in file order.
    estimator
        The ``filter:`` section.
    e2e
        How received E2E protection is checked, with per-message overrides.
    output
        What is broadcast.
    """

    path: Path
    dbc_paths: tuple[Path, ...]
    database: Layout
    bus: Mapping[str, Any]
    rate_hz: float
    vehicle: VehicleParameters
    tyre: TyreParameters
    bindings: tuple[SignalBinding, ...]
    estimator: EstimatorSettings
    e2e: E2ESettings
    output: OutputSettings

    def make_decoder(self) -> SignalDecoder:
        """Build a fresh decoder of the configured inputs (each owns its freshness state)."""
        return SignalDecoder(
            self.database,
            self.bindings,
            wheel_radius_m=self.vehicle.wheel_radius_m,
            steering_ratio=self.vehicle.steering_ratio,
            e2e=self.e2e,
        )

    def make_encoder(self) -> EstimateEncoder:
        """Build a fresh encoder of the output messages (each owns its alive counters).

        It encodes all the output messages; send only those in :attr:`output_frame_keys`.
        """
        return EstimateEncoder(self.database)

    def make_estimator(self) -> MuEstimator | MultipleModelEstimator:
        """Build a fresh estimator running at :attr:`rate_hz`."""
        return make_estimator(self.vehicle, self.tyre, self.estimator, self.rate_hz)

    @property
    def output_frame_keys(self) -> frozenset[tuple[int, bool]]:
        """The ``(arbitration_id, is_extended_id)`` to send; empty when output is disabled."""
        if not self.output.enabled:
            return frozenset()
        messages = (self.database.get_message_by_name(n) for n in self.output.messages)
        return frozenset((m.frame_id, m.is_extended_frame) for m in messages)
