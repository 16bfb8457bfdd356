"""Output files of an analysis result: one name per result, the same from the command
line, the ROS node and the library.

:func:`file_stem` names a result (``campbell``, ``eigen_loci``, ``root_locus``,
``unbalance_response``, ``static_response``, ``sensitivity_<bearing>_<axis>``,
``api617``); :func:`write_result` writes its bundle ``<stem>.csv``, ``.json``, ``.png``
and ``.rrd`` into one folder, CSV and JSON first so the numbers survive a failing figure.
Every path is resolved and must lie inside that folder (:mod:`.output_paths`): a name built
from machine data cannot leave it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .output_paths import inside, safe_stem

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

    stem = safe_stem(file_stem(result))
    paths = {ext: inside(out, f"{stem}.{ext}") for ext in ("csv", "json", "png", "rrd")}
    files = [result.to_csv(paths["csv"]), result.to_json(paths["json"]),
             result.plot(paths["png"], **(plot_options or {}))]
    if recording:
        rrd = paths["rrd"]
        rec = recording_to_file(rrd, f"amb_analysis_{stem}_{result.machine_name}")
        try:
            result.log_to(rec)
        finally:
            rec.disconnect()
        files.append(rrd)
    return files
