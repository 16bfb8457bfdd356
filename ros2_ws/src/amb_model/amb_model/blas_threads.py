"""One BLAS thread in the node processes, whatever the environment says.

The twin's matrices are small (tens of states) and its two node processes share the
machine's cores with DDS threads: a threaded OpenBLAS there only adds contention. Measured
on the 2-core host, the realtime model's start-up step time (p99) was 4549 µs with
OpenBLAS's default thread count against 151-382 µs with ``OPENBLAS_NUM_THREADS=1``. The
Makefile sets that variable, but a node started by ``ros2 run`` or a launch file does not
get it, and it must be set before numpy loads to take effect. :func:`limit_blas_threads`
applies the limit at run time instead, through the ``*_set_num_threads`` entry points of
the OpenBLAS copies that numpy and scipy bundle (their wheels ship one each).
"""

from __future__ import annotations

import ctypes
import importlib.util
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["blas_threads", "limit_blas_threads"]

# the symbols of scipy-openblas (numpy's build is the 64-bit-integer one)
_SETTERS = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
            "openblas_set_num_threads")
_GETTERS = ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads",
            "openblas_get_num_threads")


def _bundled_openblas() -> list[Path]:
    """The OpenBLAS libraries in the numpy and scipy wheels' ``<pkg>.libs`` folders."""
    out = []
    for pkg in ("numpy", "scipy"):
        spec = importlib.util.find_spec(pkg)
        if spec is None or spec.origin is None:
            continue
        libs = Path(spec.origin).parent.parent / f"{pkg}.libs"
        out += sorted(libs.glob("lib*openblas*.so*"))
    return out


def _entry(lib: ctypes.CDLL, names: tuple[str, ...]):
    for name in names:
        fn = getattr(lib, name, None)
        if fn is not None:
            return fn
    return None


def limit_blas_threads(n: int = 1) -> dict[str, int]:
    """Set every bundled OpenBLAS to ``n`` threads; returns ``{library file: threads now}``
    (empty when numpy and scipy use another BLAS, which is then left alone)."""
    try:  # load the libraries first: the same handles are then used
        import numpy  # noqa: F401
        import scipy.linalg  # noqa: F401
    except ImportError:
        return {}

    out = {}
    for path in _bundled_openblas():
        try:
            lib = ctypes.CDLL(str(path))
        except OSError:  # not loadable here: left as it is
            continue
        setter, getter = _entry(lib, _SETTERS), _entry(lib, _GETTERS)
        if setter is None:
            continue
        setter(ctypes.c_int(n))
        out[path.name] = int(getter()) if getter is not None else n
    return out


def _thread_counts() -> dict[str, int]:
    """``{library file: threads}`` of every bundled OpenBLAS that reports its count."""
    out = {}
    for path in _bundled_openblas():
        try:
            lib = ctypes.CDLL(str(path))
        except OSError:
            continue
        getter = _entry(lib, _GETTERS)
        if getter is not None:
            out[str(path)] = int(getter())
    return out


@contextmanager
def blas_threads(n: int = 1) -> Iterator[None]:
    """Run a block with ``n`` BLAS threads, then restore each library's count. The twin's
    offline simulation runs so, to give the very numbers of the node processes (which run
    with one thread): a threaded product sums in another order, 1e-14 apart."""
    before = _thread_counts()
    try:
        limit_blas_threads(n)
        yield
    finally:
        for path, count in before.items():
            lib = ctypes.CDLL(path)
            setter = _entry(lib, _SETTERS)
            if setter is not None:
                setter(ctypes.c_int(count))
