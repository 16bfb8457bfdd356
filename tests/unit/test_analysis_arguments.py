"""Bad arguments to the analyses are refused with the argument named."""

import numpy as np
import pytest

import amb_analysis as aa
from amb_model.machine import Unbalance


@pytest.mark.parametrize(("call", "message"), [
    (lambda m: aa.unbalance_response(m, 100.0, [6]), r"speeds: expected a non-empty 1-D"),
    (lambda m: aa.unbalance_response(m, [100.0], [2.7]), r"nodes: expected an integer"),
    (lambda m: aa.eigenvalues(m, float("nan")), r"speed: must be finite"),
    (lambda m: aa.campbell(m, [300.0, 100.0]), r"speeds: must be in ascending order"),
    (lambda m: aa.discrete_eigenvalues(m, 0.0, 1e-4, delay_steps=1.5),
     r"delay_steps: expected an integer >= 0"),
    (lambda m: aa.sensitivity(m, "A", [10.0, -1.0]), r"frequencies_hz: every value must be > 0"),
])
def test_bad_analysis_arguments_are_refused_with_the_argument_named(flexible_amb_rotor, call,
                                                                    message):
    m = flexible_amb_rotor.model_copy(update={"unbalance": [Unbalance(node=6, me=1e-5)]})
    with pytest.raises(ValueError, match=message):
        call(m)


def test_sensitivity_accepts_frequencies_in_any_order(flexible_amb_rotor):
    f = np.linspace(10.0, 2000.0, 200)
    a = aa.sensitivity(flexible_amb_rotor, "A", f)
    b = aa.sensitivity(flexible_amb_rotor, "A", f[::-1])
    assert a.peak == b.peak and a.peak_frequency_hz == b.peak_frequency_hz
