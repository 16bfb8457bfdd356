"""Pure core of the AMB controller: control laws (eq. 9-13), their controllable
canonical realisation, discretisation and a multi-axis sampled controller with
current limit and anti-windup. No ROS and no amb_model imports here."""

from .discrete import METHODS, DiscreteController, DiscreteStateSpace, discretise
from .laws import (
    channel_tf,
    controller_tf,
    first_order_lag,
    pid_parallel,
    pid_series,
    polynomial_tf,
)
from .realisation import feedback, realise, series
from .transfer_function import StateSpace, TransferFunction

__all__ = [
    "METHODS",
    "DiscreteController",
    "DiscreteStateSpace",
    "StateSpace",
    "TransferFunction",
    "channel_tf",
    "controller_tf",
    "discretise",
    "feedback",
    "first_order_lag",
    "pid_parallel",
    "pid_series",
    "polynomial_tf",
    "realise",
    "series",
]
