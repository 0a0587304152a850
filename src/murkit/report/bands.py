"""Percentile bands of a sweep's ``bands.csv``: columns ``<signal>.p<NN>`` grouped by signal."""

from __future__ import annotations

import re

import numpy as np

_PERCENTILE_RE = re.compile(r"^(?P<signal>.+)\.p(?P<pct>\d{1,3}(?:\.\d+)?)$")


def percentile_groups(columns: dict[str, np.ndarray]) -> dict[str, dict[float, np.ndarray]]:
    """Group ``bands.csv`` columns named ``<signal>.p<NN>`` by signal.

    Parameters
    ----------
    columns : dict of str to (N,) ndarray
        Table columns; ``t`` and names without a ``.p<NN>`` suffix are left out.

    Returns
    -------
    dict of signal name to {percentile: (N,) ndarray}
    """
    groups: dict[str, dict[float, np.ndarray]] = {}
    for name, values in columns.items():
        match = _PERCENTILE_RE.match(name)
        if match is None:
            continue
        groups.setdefault(match["signal"], {})[float(match["pct"])] = values
    return groups
