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
from .compliance import Compliance, compliance
from .convergence import modal_convergence
from .critical_speed_map import CriticalSpeedMap, critical_speed_map
from .design_study import Grid, Study, Tolerance, study
from .eigen import eigenvalues
from .loop_transfer import LoopTransfer, Margins, loop_transfer, stability_margins
from .modal_response import ModalAccuracyError, ModalFallbackWarning
from .mode_shapes import ModeShapes, critical_mode_shapes, mode_shapes
from .outputs import file_stem, write_result
from .response import StaticResponse, UnbalanceResponse, static_response, unbalance_response
from .rotor_geometry import RotorGeometry, rotor_geometry
from .sampled_loop import discrete_eigenvalues
from .sensitivity import Sensitivity, iso_zone, sensitivity

__all__ = [
    "CRITICAL_DAMPING_RATIO", "Api617Audit", "api617", "file_stem", "write_result",
    "Campbell", "ClosedLoop", "EigenLoci", "RootLocus", "Sensitivity", "StaticResponse",
    "UnbalanceResponse", "campbell", "closed_loop", "discrete_eigenvalues", "eigen_loci",
    "eigenvalues", "iso_zone", "modal_convergence", "root_locus", "sensitivity",
    "static_response", "unbalance_response",
    # design views
    "Compliance", "CriticalSpeedMap", "LoopTransfer", "Margins", "ModeShapes", "RotorGeometry",
    "compliance", "critical_mode_shapes", "critical_speed_map", "loop_transfer",
    "mode_shapes", "rotor_geometry", "stability_margins",
    # design studies and the modal sweeps' accuracy guard
    "Grid", "ModalAccuracyError", "ModalFallbackWarning", "Study", "Tolerance", "study",
]
