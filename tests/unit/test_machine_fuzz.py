"""Property-based: from any machine dict, the schema and every analysis either work (with
finite results) or raise MachineError. No raw ZeroDivisionError, OverflowError,
LinAlgError, RecursionError ... may escape from a machine that loaded.

Profiles (tests/unit/conftest.py): ``ci`` (default: fixed seed, a few hundred machines)
and ``fuzz`` (``make fuzz``: HYPOTHESIS_PROFILE=fuzz, 10 000 mutated machines, random seed).
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from machine_strategies import mutated_machines, valid_machines

import amb_analysis as aa
from amb_model.machine import Machine, MachineError

SPEEDS = np.array([0.0, 500.0, 2000.0])  # rad/s
FREQS = np.geomspace(1.0, 5000.0, 24)  # Hz


def run_analyses(machine: Machine) -> list[str]:
    """Every analysis on ``machine``; each may raise MachineError only. Returns the
    names of those that completed (their results checked finite)."""
    done = []

    def attempt(name, fn):
        try:
            fn()
        except MachineError:
            return
        done.append(name)

    def finite(x, what):
        x = np.asarray(x)
        assert np.all(np.isfinite(x)), f"{what}: non-finite result"

    attempt("eigenvalues", lambda: finite(aa.eigenvalues(machine, 300.0), "eigenvalues"))
    attempt("open_loop", lambda: finite(aa.eigenvalues(machine, 0.0, closed_loop=False),
                                        "open-loop eigenvalues"))
    attempt("campbell", lambda: finite(aa.campbell(machine, SPEEDS).eigenvalues, "campbell"))
    if machine.unbalance:
        attempt("unbalance", lambda: finite(
            aa.unbalance_response(machine, SPEEDS[1:]).displacement, "unbalance response"))
    attempt("static", lambda: finite(aa.static_response(machine, 100.0).displacement,
                                     "static response"))
    if machine.magnetic_bearings:
        name = machine.magnetic_bearings[0].name
        attempt("sensitivity", lambda: finite(
            aa.sensitivity(machine, name, FREQS, speed=100.0).S, "sensitivity"))

        def discrete():
            s = aa.discrete_eigenvalues(machine, 100.0, 1e-4, delay_steps=1)
            assert not np.any(np.isnan(s)), "discrete eigenvalues: nan"
            assert np.all(np.isfinite(s.imag)) and not np.any(s.real == np.inf)
        attempt("discrete", discrete)
    return done


def _tally(outcome: str) -> None:
    """One line per machine to AMB_FUZZ_TALLY (make fuzz): the count survives a time bound."""
    path = os.environ.get("AMB_FUZZ_TALLY")
    if path:
        with open(path, "a") as f:
            f.write(outcome + "\n")


def check(d: dict) -> None:
    try:
        machine = Machine.from_dict(d)
    except MachineError as exc:
        assert str(exc), "a MachineError must say what is wrong"
        event("refused by the schema")
        _tally("refused")
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ill-conditioning warnings are allowed, not errors
        try:
            done = run_analyses(machine)
        except BaseException as exc:
            _tally(f"DEFECT {type(exc).__name__}: {' '.join(str(exc).split())[:200]}")
            raise
    _tally(f"loaded {len(done)}")
    event(f"loaded, {len(done)} analyses completed")
    event("loaded" if done else "loaded, every analysis refused")


COMMON = dict(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                     HealthCheck.filter_too_much])
# the profile's budget (ci: 300, fuzz: 10 000) for the mutations; a third of it for the
# valid machines, which run every analysis and cost ~5x more each
BUDGET = settings.default.max_examples


@settings(max_examples=max(20, BUDGET // 6), **COMMON)
@given(valid_machines())
def test_valid_machines_load_and_every_analysis_works_or_says_why(d):
    machine = Machine.from_dict(d)  # the valid strategy stays inside the bounds
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            done = run_analyses(machine)
        except BaseException as exc:
            _tally(f"DEFECT {type(exc).__name__}: {' '.join(str(exc).split())[:200]}")
            raise
    _tally(f"loaded {len(done)}")
    # the eigenvalue analyses never need more than a loaded machine
    assert {"eigenvalues", "open_loop", "campbell"} <= set(done), done


@settings(max_examples=BUDGET, **COMMON)
@given(mutated_machines())
def test_mutated_machines_raise_only_machine_error(d):
    check(d)


@settings(max_examples=min(BUDGET, 300), **COMMON)
@given(st.one_of(st.none(), st.integers(), st.text(max_size=20), st.lists(st.integers()),
                 st.dictionaries(st.text(max_size=8), st.integers(), max_size=4)))
def test_anything_that_is_not_a_machine_raises_machine_error(d):
    with pytest.raises(MachineError):
        Machine.from_dict(d)
