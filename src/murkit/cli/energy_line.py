"""The console's energy line of a run: every term of the balance, and why it may not close (issue 19, item 6)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

COARSE_STEP_RELATIVE = 1e-3
"""Balance errors above this fraction of the largest flow (and below the run-time stop, murkit.sim.runaway) get
a word about the step: a sound RK4 step closes the balance to 1e-9 or better on the shipped examples."""


def energy_line(e: Mapping[str, Any], *, in_current: bool) -> str:
    """``  energy: thrusters .. J, external .. J, dissipated .. J, [projections .. J,] stored .. J; balance ..``.

    Parameters
    ----------
    e : mapping
        The ``"energy"`` entry of ``summary.json`` (:meth:`murkit.sim.energy.EnergyBalance.to_dict`, J).
    in_current : bool
        Whether the run had a water current (the balance cannot close: the current's work on the hulls is not
        one of its terms).
    """
    terms = [f"thrusters {e['thruster_work_J']:.4g} J", f"external {e['external_work_J']:.4g} J",
             f"dissipated {e['dissipated_J']:.4g} J"]  # fmt: skip
    if e.get("projections_J"):
        terms.append(f"projections {e['projections_J']:+.4g} J")
    terms.append(f"stored {e['final_J'] - e['initial_J']:+.4g} J")
    line = f"  energy: {', '.join(terms)}; balance error {e['error_J']:.2e} J"
    if "electrical_J" in e:
        line += f"; electrical (battery) {e['electrical_J']:.4g} J"
    if in_current:
        line += (
            " (in a current the balance does not close: the damping acts on the speed through the water, so the "
            "current's work on the hulls is not one of the terms)"
        )
    elif e.get("relative_error", 0.0) > COARSE_STEP_RELATIVE:
        line += (
            f" ({100 * e['relative_error']:.2g} % of the largest flow: the step dt may be too long for the forces "
            "applied; halve it to check)"
        )
    return line
