"""Analyses of the exact AMB closed loop: eigenvalues, Campbell, loci, responses, sensitivity.

``import amb_analysis as aa``; speeds in rad/s, frequencies in rad/s unless the name
says ``_hz``/``_rpm``. Eigenvalues are ``s`` of ``q = q0 e^{st}``. The core never imports
rclpy; the ROS nodes live in :mod:`amb_analysis.analysis_node` and friends.
"""

from .campbell import Campbell, EigenLoci, RootLocus, campbell, eigen_loci, root_locus
from .closed_loop import ClosedLoop, closed_loop
from .convergence import modal_convergence
from .design_study import Grid, Study, Tolerance, study
from .eigen import eigenvalues
from .modal_response import ModalAccuracyError, ModalFallbackWarning
from .response import StaticResponse, UnbalanceResponse, static_response, unbalance_response
from .sampled_loop import discrete_eigenvalues
from .sensitivity import Sensitivity, iso_zone, sensitivity

__all__ = [
    "Campbell", "ClosedLoop", "EigenLoci", "Grid", "ModalAccuracyError",
    "ModalFallbackWarning", "RootLocus", "Sensitivity", "StaticResponse", "Study", "Tolerance",
    "UnbalanceResponse", "campbell", "closed_loop", "discrete_eigenvalues", "eigen_loci",
    "eigenvalues", "iso_zone", "modal_convergence", "root_locus", "sensitivity",
    "static_response", "study", "unbalance_response",
]
