"""The ``target`` section of docking scenario files: a morphology as port pairs (issue 18, items 1 and 5).

``target: {pairs: [[v1.front, v2.back], [v2.front, v3.back]], capture: {...}, weld: true}`` names the ports
that must meet (declared per vehicle under ``vehicles.<name>.ports``). The checks here refuse, at the key that
is wrong and with a did-you-mean where a name is close to a known one: an unknown vehicle or port, a pair
within one vehicle, two pairs joining the same two vehicles, a pair over no link, a target that leaves a
vehicle out of the formed part, top-level ``capture`` rules next to a target (the target's own tolerances
apply to every pair), and the 6-DOF plant (no declared ports). With the domain built,
:func:`check_initial_clearance` refuses initial poses whose hulls are closer than the clearance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from murkit.docking.clearance import initial_clearance_violations
from murkit.docking.setup import CaptureSpec, DockingScenario, PortPair
from murkit.errors import ScenarioError
from murkit.formats.schema_errors import did_you_mean
from murkit.scenario.docking_schema import DockingScenarioFile


def unknown_name(what: str, name: str, known: Sequence[str]) -> str:
    """``unknown <what> 'name'`` with a did-you-mean among the known names when one is close."""
    guess = did_you_mean(name, list(known))
    hint = f": did you mean '{guess}'?" if guess else f" (known: {', '.join(sorted(known)) or 'none'})"
    return f"unknown {what} {name!r}{hint}"


def _port_ref(doc: DockingScenarioFile, ref: str, key: str, file: str | None) -> tuple[str, str]:
    """``vehicle.port`` split and checked against the declared vehicles and ports."""
    vehicle, _, port = ref.partition(".")
    if vehicle not in doc.vehicles:
        raise ScenarioError(unknown_name("vehicle", vehicle, list(doc.vehicles)), file=file, key=key)
    ports = list(doc.vehicles[vehicle].ports)
    if port not in ports:
        msg = unknown_name(f"port of {vehicle}", port, ports)
        if not ports:
            msg += f"; declare the vehicle's ports under vehicles.{vehicle}.ports"
        raise ScenarioError(msg, file=file, key=key)
    return vehicle, port


def _connected(names: list[str], couples: list[frozenset[str]]) -> bool:
    seen, todo = {names[0]}, [names[0]]
    while todo:
        v = todo.pop()
        for c in couples:
            if v in c:
                for w in c - seen:
                    seen.add(w)
                    todo.append(w)
    return len(seen) == len(names)


def check_target(doc: DockingScenarioFile, linked: set[frozenset[str]], file: str | None) -> None:
    """Refuse a target that cannot be assembled as written (module docstring), at its key.

    Parameters
    ----------
    doc : DockingScenarioFile
    linked : set of frozenset
        The scenario's links (with a target and no ``links`` key, every two vehicles).
    file : str or None
    """
    if doc.target is None:
        return
    if doc.capture:
        raise ScenarioError(
            "with a target the capture tolerances are the target's (target.capture), for every pair; remove "
            "the capture rules",
            file=file,
            key="capture",
        )
    if doc.simulation.plant != "planar":
        raise ScenarioError(
            "a target morphology needs the planar plant, whose vehicles declare their ports "
            "(simulation.plant: planar); the 6-DOF plant docks two vehicles at their dock points",
            file=file,
            key="target",
        )
    couples: list[frozenset[str]] = []
    for i, pair in enumerate(doc.target.pairs):
        (a, _), (b, _) = (_port_ref(doc, ref, f"target.pairs[{i}][{j}]", file) for j, ref in enumerate(pair))
        couple = frozenset((a, b))
        if a == b:
            raise ScenarioError(
                "a pair must join two different vehicles", file=file, key=f"target.pairs[{i}]"
            )
        if couple in couples:
            raise ScenarioError(
                f"{a} and {b} are already joined by target.pairs[{couples.index(couple)}]: one pair per two "
                "vehicles",
                file=file,
                key=f"target.pairs[{i}]",
            )
        if couple not in linked:
            raise ScenarioError(
                f"{a} and {b} are not linked: add [{a}, {b}] to 'links' (the pair's consensus is negotiated over "
                "that link), or leave 'links' out to link every two vehicles",
                file=file,
                key=f"target.pairs[{i}]",
            )
        couples.append(couple)
    names = list(doc.vehicles)
    if not _connected(names, couples):
        raise ScenarioError(
            "the pairs leave some vehicles out of the formed part: every vehicle must be joined to the others "
            "through the pairs",
            file=file,
            key="target.pairs",
        )


def target_pairs(doc: DockingScenarioFile) -> tuple[PortPair, ...]:
    """The target's port pairs (empty without a target); call after :func:`check_target`."""
    if doc.target is None:
        return ()
    out = []
    for ref_a, ref_b in doc.target.pairs:
        a, _, pa = ref_a.partition(".")
        b, _, pb = ref_b.partition(".")
        out.append(PortPair(a=a, a_port=pa, b=b, b_port=pb))
    return tuple(out)


def target_captures(doc: DockingScenarioFile) -> tuple[CaptureSpec, ...]:
    """One capture rule per pair of the target, on its two ports, with ``target.capture``'s tolerances."""
    if doc.target is None:
        return ()
    tol = doc.target.capture
    return tuple(
        CaptureSpec(
            between=pair.between,
            ports=(pair.a_port, pair.b_port),
            position_tol=tol.position_tol,
            heading_tol=math.radians(tol.heading_tol_deg),
            speed_tol=tol.speed_tol,
        )
        for pair in target_pairs(doc)
    )


def check_initial_clearance(scenario: DockingScenario, file: str | None) -> None:
    """Refuse initial poses whose hulls are closer than allowed (issue 18, item 5), naming both vehicles.

    See :func:`murkit.docking.clearance.initial_clearance_violations`.
    """
    found = initial_clearance_violations(scenario)
    if not found:
        return
    c = found[0]
    more = f" ({len(found) - 1} more couple(s) likewise)" if len(found) > 1 else ""
    raise ScenarioError(
        f"at the initial poses the hulls of {c.a} and {c.b} are {c.distance:.3f} m apart (centre to centre), "
        f"closer than the {c.d_min:.3f} m their hull radii and controller.clearance "
        f"({scenario.clearance:g} m; none between the two ports of a target pair) allow; move "
        f"{c.a} or {c.b} apart{more}",
        file=file,
        key=f"vehicles.{c.b}.initial.position",
    )
