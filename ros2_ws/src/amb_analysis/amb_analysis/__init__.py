"""Analyses of the exact AMB closed loop: eigenvalues, Campbell, loci, responses, sensitivity.

``import amb_analysis as aa``; speeds in rad/s, frequencies in rad/s unless the name
says ``_hz``/``_rpm``. Eigenvalues are ``s`` of ``q = q0 e^{st}``. The core never imports
rclpy; the ROS nodes live in :mod:`amb_analysis.analysis_node` and friends.
"""

from .api617 import Api617Audit, api617
from .campbell import (
                       CRITICAL_DAMPING_RATIO,
                       Campbell,
                       EigenLoci,
                       RootLocus,
                       campbell,
                       eigen_loci,
                       root_locus,
)
from .closed_loop import ClosedLoop, closed_loop
from .convergence import modal_convergence
from .eigen import eigenvalues
from .outputs import file_stem, write_result
from .response import StaticResponse, UnbalanceResponse, static_response, unbalance_response
from .sampled_loop import discrete_eigenvalues
from .sensitivity import Sensitivity, iso_zone, sensitivity

__all__ = [
    "CRITICAL_DAMPING_RATIO", "Api617Audit", "api617", "file_stem", "write_result",
    "Campbell", "ClosedLoop", "EigenLoci", "RootLocus", "Sensitivity", "StaticResponse",
    "UnbalanceResponse", "campbell", "closed_loop", "discrete_eigenvalues", "eigen_loci",
    "eigenvalues", "iso_zone", "modal_convergence", "root_locus", "sensitivity",
    "static_response", "unbalance_response",
]
