"""The estimator core: input conditioning, vehicle-speed observer and the mu filter.

:class:`~mu_can.estimator.mu_estimator.MuEstimator` is the one core that replay, the daemon
and the tests all drive: ``step(t_ns, signals)``, no I/O, no clock, no allocation per step.
:class:`~mu_can.estimator.multiple_model.MultipleModelEstimator` runs it in both tyre-model
forms (model auto); :func:`make_estimator` builds what the settings ask for.
"""

from mu_can.estimator.mu_estimator import MuEstimator
from mu_can.estimator.multiple_model import MultipleModelEstimator, make_estimator
from mu_can.estimator.settings import EstimatorSettings
from mu_can.estimator.signals import Signal
from mu_can.estimator.status import Status

__all__ = [
    "EstimatorSettings",
    "MuEstimator",
    "MultipleModelEstimator",
    "Signal",
    "Status",
    "make_estimator",
]
