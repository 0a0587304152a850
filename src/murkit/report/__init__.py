"""Reports of result folders: PNG figures (matplotlib), a self-contained HTML report with a 3-D replay, MCAP.

Entry points: :func:`write_report` (``DIR/report.html``), :func:`write_figures` (``DIR/figures/*.png``),
:func:`write_mcap` (``DIR/run.mcap``, ROS 2 or JSON flavour; :func:`export_mcap` the JSON one) and :func:`load_result` (the validated contents of a folder).
They are imported on first use, so ``from murkit.report import export_mcap`` does not load plotly or
matplotlib.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from murkit.report.figures import write_figures
    from murkit.report.html import HTML_MAX_SAMPLES, render_report, write_report
    from murkit.report.mcap_export import export_mcap, write_mcap
    from murkit.report.result_data import ResultData, load_result

_EXPORTS: dict[str, str] = {
    "HTML_MAX_SAMPLES": "murkit.report.html",
    "ResultData": "murkit.report.result_data",
    "export_mcap": "murkit.report.mcap_export",
    "load_result": "murkit.report.result_data",
    "render_report": "murkit.report.html",
    "write_figures": "murkit.report.figures",
    "write_mcap": "murkit.report.mcap_export",
    "write_report": "murkit.report.html",
}

__all__ = [
    "HTML_MAX_SAMPLES",
    "ResultData",
    "export_mcap",
    "load_result",
    "render_report",
    "write_figures",
    "write_mcap",
    "write_report",
]


def __getattr__(name: str) -> Any:
    """Import the public names lazily (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'murkit.report' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
