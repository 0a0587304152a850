"""``murkit presets [NAME | FILE] [--thrust-map]``: the shipped vehicle presets and their sources (spec 07).

Without an argument it lists every shipped preset (name, description, configuration, water, sources). With a
preset name, or the path of a preset file (e.g. a copy of ``TEMPLATE.yaml``), it shows that preset in full:
each value in murkit's conventions (SI, body origin at the CoM, positive magnitudes) with its status
(measured / derived / assumed), rule and source. An unknown name exits with status 2 and lists the names.
With ``--thrust-map`` it prints the preset's thrust maps instead (:mod:`murkit.cli.thrust_map`).
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from typing import TYPE_CHECKING, Any

from murkit.cli.thrust_map import add_thrust_map_arguments, run_thrust_map, wants_thrust_map

if TYPE_CHECKING:
    from murkit.params.preset import Preset, Provenance

_WIDTH = 110
_UNITS = {
    "added_mass": ("kg", "kg m^2"),
    "linear_damping": ("kg/s", "kg m^2/s"),
    "quadratic_damping": ("kg/m", "kg m^2"),
}


def register(sub: Any) -> None:
    """Add the ``presets`` subcommand."""
    parser = sub.add_parser(
        "presets",
        help="list the shipped vehicle presets and their sources, or show one in full",
        description=(
            "Without NAME: list the shipped presets (name, description, configuration, sources). With NAME "
            "(a shipped preset, or the path of a preset .yaml file): show every value with its status "
            "(measured / derived / assumed), rule and source."
        ),
    )
    parser.add_argument("name", nargs="?", metavar="NAME", help="preset name or preset file to show in full")
    add_thrust_map_arguments(parser)
    parser.set_defaults(func=run)


def _fmt(x: Any) -> str:
    import numpy as np

    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        return f"{float(arr):.6g}"
    return "[" + ", ".join(f"{float(v):.6g}" for v in arr.reshape(-1)) + "]"


def _wrap(text: str, indent: str) -> str:
    return textwrap.fill(
        " ".join(text.split()), width=_WIDTH, initial_indent=indent, subsequent_indent=indent
    )


def _entry(label: str, value: str, prov: Provenance | None) -> list[str]:
    lines = [f"  {label} = {value}"]
    if prov is not None:
        tag = prov.status if prov.rule is None else f"{prov.status} (rule: {prov.rule})"
        lines.append(_wrap(f"{tag}; {prov.source}", "      "))
    return lines


def format_list() -> str:
    """Text of ``murkit presets``: one block per shipped preset."""
    from murkit.params.preset import SHIPPED_PRESETS, load_preset, template_path

    blocks = []
    for name in SHIPPED_PRESETS:
        p = load_preset(name)
        lines = [f"{p.name}", _wrap(p.description, "    ")]
        lines.append(_wrap(f"configuration: {p.configuration}; water: {p.water}", "    "))
        lines.extend(_wrap(f"source: {s}", "    ") for s in p.sources)
        blocks.append("\n".join(lines))
    footer = (
        f"Show one in full with 'murkit presets NAME'. Template for your own vehicle: {template_path()} "
        "(check your copy with 'murkit presets FILE')."
    )
    return "\n\n".join(blocks) + "\n\n" + _wrap(footer, "") + "\n"


def format_preset(p: Preset) -> str:
    """Text of ``murkit presets NAME``: every value of one preset with its provenance."""
    import numpy as np

    from murkit.params.vehicle import DOF_NAMES

    prov = p.provenance
    par = p.params
    out = [f"{p.name}", _wrap(p.description, "    "), ""]
    out.append(f"configuration: {p.configuration}")
    out.append(f"water: {p.water}")
    out.append(f"file: {p.source_file}")
    out.extend(_wrap(f"source: {s}", "") for s in p.sources)
    if p.notes:
        out.append(_wrap(f"notes: {p.notes}", ""))
    out.append("")
    out.append("Values (SI; body origin at the CoM; hydrodynamic coefficients as positive magnitudes):")
    if np.any(p.r_g != 0.0):
        out.extend(
            _entry("r_g (CoM offset in the file's frame, removed)", _fmt(p.r_g) + " m", prov.get("r_g"))
        )
    out.extend(_entry("mass", f"{_fmt(par.mass)} kg", prov["mass"]))
    inertia = par.inertia
    shown = (
        _fmt(np.diag(inertia)) + " (diagonal)"
        if np.allclose(inertia, np.diag(np.diag(inertia)))
        else _fmt(inertia)
    )
    out.extend(_entry("inertia about the CoM", f"{shown} kg m^2", prov["inertia"]))
    for key, (lin_unit, rot_unit) in _UNITS.items():
        values = getattr(par, key)
        for i, axis in enumerate(DOF_NAMES):
            unit = lin_unit if i < 3 else rot_unit
            out.extend(_entry(f"{key}.{axis}", f"{_fmt(values[i])} {unit}", prov[f"{key}.{axis}"]))
    out.extend(_entry("r_b (centre of buoyancy)", _fmt(par.r_b) + " m", prov["r_b"]))
    buoyancy = "neutral (B = W)" if par.volume is None else f"volume {_fmt(par.volume)} m^3 (B = rho g V)"
    out.extend(_entry("buoyancy", buoyancy, prov["buoyancy"]))
    if p.size is not None:
        out.extend(_entry("size [length, width, height]", _fmt(p.size) + " m", prov.get("size")))
    if p.thrusters:
        out.append(f"  thrusters ({len(p.thrusters)}):")
        shown_model: tuple[Any, Provenance | None] | None = None
        for t in p.thrusters:
            out.extend(
                _entry(
                    f"  {t.name}",
                    f"position {_fmt(t.position)} m, direction {_fmt(t.direction)}, "
                    f"pwm {_fmt(t.pwm_min_us)}..{_fmt(t.pwm_max_us)} us",
                    prov.get(f"thrusters.{t.name}"),
                )
            )
            model_prov = prov.get(f"thrusters.{t.name}.model")
            if shown_model != (t.model, model_prov):
                shown_model = (t.model, model_prov)
                fields = ", ".join(f"{k}={_fmt(getattr(t.model, k))}" for k in t.model.__slots__)
                text = _wrap(f"{type(t.model).__name__}({fields})", "      ").lstrip()
                label = f"  model (from {t.name} on)"
                out.extend(_entry(label, text, model_prov))
    else:
        out.append("  thrusters: none (passive)")
    for name, port in p.ports.items():
        out.extend(
            _entry(
                f"port '{name}'",
                f"position {_fmt(port.position)} m, normal {_fmt(port.normal)}",
                prov.get(f"ports.{name}"),
            )
        )
    return "\n".join(out) + "\n"


def run(args: argparse.Namespace) -> int:
    """List the shipped presets, or show one (errors propagate as ParameterError: exit status 2)."""
    from murkit.params.preset import load_preset

    if wants_thrust_map(args):
        return run_thrust_map(args)
    if args.name is None:
        sys.stdout.write(format_list())
    else:
        sys.stdout.write(format_preset(load_preset(args.name)))
    return 0
