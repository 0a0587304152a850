"""Identified coefficients written as a preset file the simulator loads (spec 03; issue "the loop closes").

The output follows the preset format of :mod:`murkit.params.preset` (``murkit: 1``, tagged values with
``status`` / ``rule`` / ``source``). It starts from a *base preset* (mass, inertia, added mass, CoB, thrusters
... of the vehicle that was tested) and replaces what was identified:

- ``linear_damping`` and ``quadratic_damping`` are written per axis: an identified axis is ``status:
  measured`` with the fit, its data files and its 95 % interval as ``source``; an axis filled by a ratio rule
  is ``status: derived, rule: added-mass-ratio`` with the rule, its inputs and the scaled interval; every
  other axis keeps the base preset's value and provenance. ``added_mass`` is rewritten per axis from the base
  preset (as positive magnitudes, so a ``fossen-negative`` base becomes ``positive-magnitudes``).
- ``thrusters.model`` (and every item's own ``model``) becomes the identified thrust model: ``type: t200``
  with the fitted PWM -> RPM map and ``K_T(J)`` (or a bollard-only ``K_T0``), or ``type: pwm-static`` with the
  fitted ``K_L``, ``K_Q`` when that static map fits the bollard data better.
- for a free-decay fit (:func:`free_decay_preset`): ``r_b`` becomes ``status: measured`` with the fitted
  ``r_b,y``, ``r_b,z`` (``r_b,x`` kept; the file's body origin restored where the base gives ``r_g``), and the
  damping axes the fit set are ``measured`` in both damping vectors.

The text is validated with :func:`murkit.params.preset.preset_from_dict` before it is returned.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML

from murkit.errors import MurkitInputError
from murkit.params.preset import Preset, load_preset, preset_from_dict, read_yaml
from murkit.params.vehicle import ADDED_MASS_NAMES, DOF_NAMES, LINEAR_DAMPING_NAMES, QUADRATIC_DAMPING_NAMES
from murkit.sysid.extrapolate import DERIVED, MEASURED, Coefficient

RATIO_RULE_NAME = "added-mass-ratio"
"""The preset format's ``rule:`` name of the spec-01 added-mass ratio rules."""
HYDRO_NAMES: dict[str, tuple[str, ...]] = {
    "added_mass": ADDED_MASS_NAMES,
    "linear_damping": LINEAR_DAMPING_NAMES,
    "quadratic_damping": QUADRATIC_DAMPING_NAMES,
}
"""Coefficient names of each hydrodynamic 6-vector, in axis order."""


def load_base(base: str | Path) -> tuple[Preset, dict[str, Any]]:
    """Load a base preset (shipped name or path) and its raw file content.

    Parameters
    ----------
    base : str or Path

    Returns
    -------
    preset : Preset
    raw : dict
        The parsed file (to be edited).
    """
    preset = load_preset(base)
    assert preset.source_file is not None
    raw = read_yaml(Path(preset.source_file).read_text(encoding="utf-8"), file=preset.source_file)
    return preset, dict(raw)


PRESET_SIGNIFICANT_DIGITS = 6
"""Significant digits of the coefficients written to a preset (the intervals are far wider than that)."""


def _round(value: float) -> float:
    return float(f"{float(value):.{PRESET_SIGNIFICANT_DIGITS}g}")


def _entry(value: float, status: str, source: str, rule: str | None) -> dict[str, Any]:
    out: dict[str, Any] = {"value": _round(value), "status": status}
    if rule is not None:
        out["rule"] = rule
    out["source"] = source
    return out


def _hydro_block(preset: Preset, key: str, coefficients: Mapping[str, Coefficient]) -> dict[str, Any]:
    """One hydrodynamic 6-vector per axis: identified, derived, or the base preset's entry."""
    values = getattr(preset.params, key)
    block: dict[str, Any] = {}
    for i, (axis, name) in enumerate(zip(DOF_NAMES, HYDRO_NAMES[key], strict=True)):
        coef = coefficients.get(name)
        if coef is not None:
            ci = ""
            if coef.ci_low is not None and coef.ci_high is not None:
                ci = f"; 95 % interval [{coef.ci_low:.6g}, {coef.ci_high:.6g}]"
            rule = RATIO_RULE_NAME if coef.status == DERIVED else None
            block[axis] = _entry(coef.value, coef.status, coef.source + ci, rule)
        else:
            prov = preset.provenance[f"{key}.{axis}"]
            block[axis] = _entry(
                float(values[i]), prov.status, f"base preset '{preset.name}': {prov.source}", prov.rule
            )
    return block


def _finish(
    raw: dict[str, Any], *, name: str, description: str, source_line: str, note: str
) -> dict[str, Any]:
    raw["murkit"] = 1
    raw["name"] = name
    raw["description"] = description
    raw["sources"] = [*list(raw.get("sources", [])), source_line]
    raw["notes"] = (str(raw["notes"]).rstrip() + " " if raw.get("notes") else "") + note
    return raw


def drag_preset(
    base: str | Path,
    coefficients: Mapping[str, Coefficient],
    *,
    name: str,
    description: str,
    source_line: str,
) -> dict[str, Any]:
    """Build the base preset with identified (and ratio-derived) damping coefficients (module docstring).

    Parameters
    ----------
    base : str or Path
        Base preset.
    coefficients : mapping of name to Coefficient
        ``X_u`` ... ``N_rabsr`` entries to write (measured or derived).
    name, description : str
        Of the new preset.
    source_line : str
        Citation added to ``sources`` (the command and data files).

    Returns
    -------
    dict
        The preset mapping (validated).
    """
    preset, raw = load_base(base)
    raw.pop("sign_convention", None)
    for key in HYDRO_NAMES:
        raw[key] = _hydro_block(preset, key, coefficients if key != "added_mass" else {})
    measured = sorted(c.name for c in coefficients.values() if c.status == MEASURED)
    derived = sorted(c.name for c in coefficients.values() if c.status == DERIVED)
    note = (
        f"murkit identify drag replaced the base preset '{preset.name}' damping entries "
        f"{', '.join(measured) or 'none'} (measured) and {', '.join(derived) or 'none'} "
        "(derived by ratio rules)."
    )
    out = _finish(raw, name=name, description=description, source_line=source_line, note=note)
    validate(out)
    return out


def thruster_preset(
    base: str | Path,
    model: Mapping[str, Any],
    *,
    name: str,
    description: str,
    source_line: str,
) -> dict[str, Any]:
    """Build the base preset with its thrusters' model replaced by an identified one (module docstring).

    Parameters
    ----------
    base : str or Path
        Base preset (must have thrusters).
    model : mapping
        The thruster ``model`` entry (``type`` and fields, ``status``, ``source``).
    name, description, source_line : str
        As in :func:`drag_preset`.

    Returns
    -------
    dict

    Raises
    ------
    MurkitInputError
        If the base preset has no thrusters.
    """
    preset, raw = load_base(base)
    thrusters = raw.get("thrusters")
    if not isinstance(thrusters, dict) or not thrusters.get("items"):
        raise MurkitInputError(
            f"base preset '{preset.name}' has no thrusters to give the identified model to; choose another "
            "with --base-preset",
            key="thrusters",
        )
    thrusters = dict(thrusters)
    thrusters["model"] = {k: _round(v) if isinstance(v, float) else v for k, v in model.items()}
    thrusters["items"] = [
        {k: v for k, v in dict(item).items() if k != "model"} for item in thrusters["items"]
    ]
    raw["thrusters"] = thrusters
    note = f"murkit identify thruster replaced the thruster model of the base preset '{preset.name}'."
    out = _finish(raw, name=name, description=description, source_line=source_line, note=note)
    validate(out)
    return out


def free_decay_preset(
    base: str | Path,
    r_b: Sequence[float],
    r_b_source: str,
    coefficients: Mapping[str, Coefficient],
    *,
    name: str,
    description: str,
    source_line: str,
) -> dict[str, Any]:
    """Build the base preset with a free-decay fit's CoB and damping (module docstring).

    Parameters
    ----------
    base : str or Path
        Base preset (the tested hull).
    r_b : (3,) sequence
        Identified CoB relative to the CoM, m, in the body frame.
    r_b_source : str
        Provenance text of ``r_b`` (fit, data, intervals).
    coefficients : mapping of name to Coefficient
        Identified damping entries (``X_uabsu``, ``Y_v`` ...).
    name, description, source_line : str
        As in :func:`drag_preset`.

    Returns
    -------
    dict
        The preset mapping (validated).
    """
    preset, raw = load_base(base)
    raw.pop("sign_convention", None)
    for key in HYDRO_NAMES:
        raw[key] = _hydro_block(preset, key, coefficients if key != "added_mass" else {})
    file_r_b = [float(v) + float(g) for v, g in zip(r_b, preset.r_g, strict=True)]
    raw["r_b"] = {"value": [_round(v) for v in file_r_b], "status": MEASURED, "source": r_b_source}
    note = (
        f"murkit identify free-decay replaced the base preset '{preset.name}' CoB (r_b) and the damping "
        f"entries {', '.join(sorted(coefficients)) or 'none'} (measured)."
    )
    out = _finish(raw, name=name, description=description, source_line=source_line, note=note)
    validate(out)
    return out


def validate(data: Mapping[str, Any]) -> Preset:
    """Check a preset mapping with :func:`murkit.params.preset.preset_from_dict` (round trip through YAML)."""
    text = preset_text(data)
    return preset_from_dict(read_yaml(text), require_version=True)


def preset_text(data: Mapping[str, Any], header: Sequence[str] = ()) -> str:
    """YAML text of a preset mapping (YAML 1.2, block style for mappings, flow style for short lists).

    Parameters
    ----------
    data : mapping
    header : sequence of str
        Comment lines put first (without ``#``).

    Returns
    -------
    str
    """
    yaml = YAML(typ="safe", pure=True)
    yaml.representer.sort_base_mapping_type_on_output = False
    yaml.default_flow_style = None
    yaml.width = 110
    buf = io.StringIO()
    yaml.dump(_plain(data), buf)
    lines = [f"# {h}" for h in header]
    return "\n".join(lines) + ("\n" if lines else "") + buf.getvalue()


def _plain(obj: Any) -> Any:
    """Plain Python containers and floats (no NumPy scalars or tuples) for the YAML dumper."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, str):
        return obj.item()
    return obj
