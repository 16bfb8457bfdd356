"""One warning per sweep, not one per solve, when the linear systems are ill-conditioned.

Unreduced models keep modes up to the shaft's element frequencies, so ``j Omega I - A_CL``
spans many decades; LAPACK's solution stays backward-stable but scipy warns on every call.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager

from scipy.linalg import LinAlgWarning


@contextmanager
def sweep_warnings(what: str) -> Iterator[None]:
    """Collect LinAlgWarnings inside the block and re-emit one summary warning."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LinAlgWarning)
        yield
    others = [w for w in caught if not issubclass(w.category, LinAlgWarning)]
    for w in others:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    n = len(caught) - len(others)
    if n:
        warnings.warn(f"{what}: {n} ill-conditioned solves (typical of an unreduced model with "
                      "very high modes; retain fewer modes to improve conditioning)",
                      LinAlgWarning, stacklevel=3)
