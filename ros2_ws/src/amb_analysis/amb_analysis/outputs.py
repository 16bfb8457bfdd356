"""Output files of an analysis result: one name per result, the same from the command
line, the ROS node and the library.

:func:`file_stem` names a result (``campbell``, ``eigen_loci``, ``root_locus``,
``unbalance_response``, ``static_response``, ``sensitivity_<bearing>_<axis>``,
``api617``); :func:`write_result` writes its bundle ``<stem>.csv``, ``.json``, ``.png``
and ``.rrd`` into one folder, CSV and JSON first so the numbers survive a failing figure.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

_STEMS = {
    "Campbell": "campbell",
    "EigenLoci": "eigen_loci",
    "RootLocus": "root_locus",
    "UnbalanceResponse": "unbalance_response",
    "StaticResponse": "static_response",
    "Api617Audit": "api617",
}


def file_stem(result: Any) -> str:
    """The file name (without extension) of ``result``'s output files."""
    name = type(result).__name__
    if name == "Sensitivity":
        return f"sensitivity_{result.bearing}_{result.axis}"
    try:
        return _STEMS[name]
    except KeyError:
        raise ValueError(f"no output file name for a {name}") from None


def write_result(result: Any, out: str | Path, plot_options: dict | None = None,
                 recording: bool = True) -> list[Path]:
    """Write ``result`` as ``out/<stem>.csv``, ``.json``, ``.png`` (``result.plot(path,
    **plot_options)``) and, with ``recording``, ``.rrd``; returns the paths written."""
    from .rerun_views import recording_to_file  # rerun loads only when there is output

    out = Path(out)
    stem = file_stem(result)
    files = [result.to_csv(out / f"{stem}.csv"), result.to_json(out / f"{stem}.json"),
             result.plot(out / f"{stem}.png", **(plot_options or {}))]
    if recording:
        rrd = out / f"{stem}.rrd"
        rec = recording_to_file(rrd, f"amb_analysis_{stem}_{result.machine_name}")
        try:
            result.log_to(rec)
        finally:
            rec.disconnect()
        files.append(rrd)
    return files
