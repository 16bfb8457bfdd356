"""Rotor finite-element model, magnetic-bearing element, reductions and the modal plant.

The core never imports rclpy; the ROS node lives in :mod:`amb_model.model_node`.
"""

from .machine import Machine, MachineError

__all__ = ["Machine", "MachineError"]
