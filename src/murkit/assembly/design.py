"""The design of one assembly from the current poses: frame, thrusters, actuation, hover model and LQR gain.

:func:`design_assembly` is the path the :class:`~murkit.assembly.controller.AssemblyController` takes at every
rebuild, for each connected component with thrusters: the frame (:mod:`~murkit.assembly.frame`), the layout and
actuation report (:mod:`~murkit.assembly.allocation`), the hover linearisation in still water
(:mod:`~murkit.assembly.linearise`) and the gain (:mod:`~murkit.assembly.lqr`).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from murkit.assembly.allocation import ActuationReport, AssemblyLayout, actuation_report, assembly_layout
from murkit.assembly.frame import AssemblyFrame, assembly_frame
from murkit.assembly.linearise import LinearModel, linearise_hover
from murkit.assembly.lqr import Gains, LqrDesign, basis_capacity, design_lqr
from murkit.multibody.morphology import Morphology
from murkit.params.vehicle import Environment


@dataclass(frozen=True, kw_only=True)
class AssemblyDesign:
    """Everything built for one assembly from the current poses (see :func:`design_assembly`).

    Attributes
    ----------
    frame : AssemblyFrame
    layout : AssemblyLayout
    report : ActuationReport
    model : LinearModel
        Hover linearisation in still water.
    design : LqrDesign
    """

    frame: AssemblyFrame
    layout: AssemblyLayout
    report: ActuationReport
    model: LinearModel
    design: LqrDesign

    def __iter__(self) -> Any:
        """Unpack as ``frame, layout, report, model, design``."""
        return iter((self.frame, self.layout, self.report, self.model, self.design))


def design_assembly(
    morphology: Morphology,
    X: np.ndarray,
    names: Sequence[str],
    *,
    env: Environment,
    gains: Gains | None = None,
    period: float = 0.05,
    reference: str | None = None,
    excluded: Collection[tuple[str, int]] = (),
    voltages: Mapping[str, float] | None = None,
) -> AssemblyDesign:
    """Frame, layout, actuation report, hover linearisation and LQR of one assembly (the controller's path).

    Parameters
    ----------
    morphology : Morphology
    X : (n, 13) array
        Current morphology state (the assembly's geometry is read from it).
    names : sequence of str
        The assembly's modules (one connected component).
    env : Environment
        Water and gravity; the model uses still water (the current is not known to the controller).
    gains : Gains, optional
    period : float
        Controller period, s.
    reference : str, optional
        Module whose axes the assembly frame takes.
    excluded : collection of (module, 0-based index)
        Failed thrusters to leave out.
    voltages : mapping of module name to float, optional
        Supply voltage of each module, V, at the design: the layout's limits and dead-zone edges, hence the
        LQR's capacity scales, are taken there (absent: the maps' nominal voltage). The controller then
        updates the layout to each call's voltage (:func:`~murkit.assembly.allocation.layout_at_voltages`);
        the gain stays the design's.

    Raises
    ------
    ScenarioError
        If the assembly cannot be stabilised by its thrusters.
    """
    frame = assembly_frame(morphology, X, names, reference=reference)
    layout = assembly_layout(frame, morphology, rho=env.rho, excluded=excluded, voltages=voltages)
    report = actuation_report(layout)
    model = linearise_hover(morphology, frame, Environment(g=env.g, rho=env.rho), report.actuated)
    cap = basis_capacity(layout, report.actuated)
    design = design_lqr(model, report.actuated, cap, gains=gains, period=period)
    return AssemblyDesign(frame=frame, layout=layout, report=report, model=model, design=design)
