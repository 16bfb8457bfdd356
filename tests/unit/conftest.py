"""Shared fixtures of the unit tests."""

import pytest

from amb_model.machine import Machine


@pytest.fixture(scope="session")
def flexible_amb_rotor() -> Machine:
    bearing = {"actuator": {"ki": 80.0, "ks": 3.2e5}, "sensor": {"gain": 1e4, "tau": 3e-5},
               "amplifier": {"gain": 1.0, "tau": 1.5e-4},
               "controller": {"pid": {"kc": 1.0, "ti": 0.05, "td": 1e-3, "tau_d": 1e-4}}}
    return Machine.from_dict({
        "materials": {"steel": {"E": 2.11e11, "nu": 0.3, "rho": 7810}},
        "rotor": {"elements": [{"length": 0.6, "od": 0.04, "material": "steel", "n": 12}],
                  "masses": [{"node": 6, "m": 4.0, "jp": 0.01, "jt": 0.008}]},
        "magnetic_bearings": [{"name": "A", "actuator_node": 2, "sensor_node": 2, **bearing},
                              {"name": "B", "actuator_node": 10, "sensor_node": 10, **bearing}],
    })


# Hypothesis profiles: "ci" (default) is reproducible and short; "fuzz" is `make fuzz`.
try:
    import os

    from hypothesis import Phase, settings

    settings.register_profile("ci", max_examples=300, derandomize=True, deadline=None,
                              database=None, print_blob=True)
    # fuzz: no shrinking (a shrink of these trees can take many minutes); the failing
    # example is printed as drawn, with the blob to reproduce it
    settings.register_profile("fuzz", max_examples=10_000, derandomize=False, deadline=None,
                              database=None, print_blob=True,
                              phases=[Phase.explicit, Phase.generate])
    settings.register_profile("ci-noshrink", parent=settings.get_profile("ci"),
                              phases=[Phase.explicit, Phase.generate])
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
except ImportError:  # pragma: no cover - hypothesis is pinned in requirements.txt
    pass
