"""Modal convergence helper: n and more retained modes side by side."""

import numpy as np

import amb_analysis as aa


def test_more_modes_change_the_low_eigenvalues_less_and_less(flexible_amb_rotor):
    conv = aa.modal_convergence(flexible_amb_rotor, [4, 6, 8, None], speed=1000.0,
                                max_frequency=3000.0)
    change = conv.max_relative_change
    assert change[-1] == 0.0  # the reference against itself
    assert change[0] > change[1] > change[2] > 0
    assert change[2] < 3e-3  # 8 modes: the modes below 3000 rad/s within 0.3 % (0.20 % seen)
    assert conv.n_modes[-1] == 13  # None resolved to every Guyan DOF
    assert [r["n_modes"] for r in conv.table()] == [4, 6, 8, 13]
    assert np.all(np.abs(conv.reference.imag) < 3000.0)
