"""Vehicle presets: YAML files with provenance, their strict loader, and the :class:`Preset` they become.

The shipped presets live in ``murkit/params/presets/<name>.yaml`` (names are part of the scenario-file
contract, spec 00/06); ``TEMPLATE.yaml`` there is the documented template for a user's own vehicle (spec 07
item 4). Files are read by the scenario files' strict YAML 1.2 reader (:mod:`murkit.formats.yaml_io`: ``1e3``
is the number 1000, ``yes``/``no`` are strings; only regular UTF-8 files up to
:data:`~murkit.formats.yaml_io.MAX_FILE_BYTES`; no tags or merge keys; duplicate keys, NaN, infinities and deep
nesting refused with the key), except that anchors and aliases are accepted, each alias counted at its expanded
size (YAML dumpers write them for shared values). Every number must lie within :data:`MAX_PARAMETER` in magnitude.

File format (every unknown key is an error; see ``TEMPLATE.yaml`` for a commented example)
-----------------------------------------------------------------------------------------
Top level::

    murkit: 1                 # format version, required in files
    name: my-vehicle          # str, required
    description: "..."        # str, required
    configuration: "..."      # str, required (standard 6-thruster, Heavy 8-thruster, passive, ...)
    water: fresh              # fresh | salt | unknown: the water the source's numbers were obtained in
    sources: ["...", ...]     # citations as text, at least one
    notes: "..."              # optional free text (provenance remarks)
    sign_convention: positive-magnitudes   # or fossen-negative (optional; default positive-magnitudes)
    inertia_about: com        # or origin (optional; default com)
    mass, inertia, added_mass, linear_damping, quadratic_damping, r_b, buoyancy   # required, tagged
    r_g, thrusters, ports, size                                                 # optional, tagged
    inertia_triangle_waiver: "..."   # optional text: see "Inertia" below

Tagged values. Every number carries its provenance: ``status`` is ``measured`` (stated by the cited source:
a measurement, a CFD/boundary-element computation, or a value the source defines, as for the verification
module), ``derived`` (computed by a named ``rule`` from other values) or ``assumed`` (not in the source: a
working assumption of murkit's, said so). ``rule`` is required for, and only allowed on, derived values;
``source`` (text) is required. A scalar or vector is ``{value: ..., status: ..., rule: ..., source: ...}``.
A 6-vector (order surge, sway, heave, roll, pitch, yaw) may instead be written per axis, with the group's
``status``/``rule``/``source`` as defaults for the axes::

    linear_damping:
      source: "table P4"
      surge: {value: 0.0, status: measured}
      sway: {value: 0.26, status: derived, rule: added-mass-ratio}
      ...

Keys and units (SI): ``mass`` kg (> 0); ``inertia`` kg m^2, 3 numbers (diagonal) or a 3x3 symmetric positive
definite matrix; ``added_mass`` (kg, kg m^2), ``linear_damping`` (kg/s, kg m^2/s), ``quadratic_damping``
(kg/m, kg m^2) as positive magnitudes (spec 06); ``r_b`` centre of buoyancy in {b}, m (z down: a CoB above
the CoM has ``r_b[2] < 0``); ``buoyancy``: ``{volume: V}`` (m^3, ``B = rho g V`` at the scenario's water) or
``{neutral: true}`` (``B = W``), tagged; ``size``: hull box ``[length, width, height]``, m (> 0, for the 3-D
replay); ``thrusters`` and ``ports`` below.

Inertia. The principal moments (eigenvalues of the tensor about the CoM) must satisfy the rigid-body triangle
inequality ``I_1 <= I_2 + I_3`` (:func:`murkit.params.vehicle.check_rigid_body_inertia`); positive definiteness
alone admits tensors no mass distribution has (``diag(10, 1, 1)``). A source whose tabulated inertia violates it
can be kept as tabulated only by saying so: ``inertia_triangle_waiver`` gives the reason as text and turns the
check off for this preset (its own inertia and any override of it, so that sweeps varying its mass or inertia
work). It cannot be set by overrides. The shipped ``sphere-thruster`` and ``sphere-hull`` presets carry it for
spec 06 table P2's inertia (``Ixx + Izz = 0.15 < Iyy = 0.16`` kg m^2).

Sign convention. ``positive-magnitudes`` stores hydrodynamic coefficients as magnitudes (Fossen's
``X_udot = -5.5`` is written ``5.5``). ``fossen-negative`` files write them as the source's negative
derivatives; the loader negates them. Within one file all nonzero hydrodynamic coefficients must have the sign
of the declared convention: mixed signs are refused.

Body origin. murkit's body frame has its origin at the CoM (spec 01). A file may give ``r_g`` (CoM offset from
the file's body origin, m); the loader then moves the origin to the CoM: ``r_b``, thruster positions and port
positions are shifted by ``-r_g`` (directions, normals and the hull box are unchanged). With ``inertia_about:
origin`` the inertia is taken about the file's origin and moved to the CoM by the parallel-axis theorem,
``I_g = I_o - m (|r_g|^2 I3 - r_g r_g^T)``; with ``inertia_about: com`` (default) it is used as given. The
hydrodynamic coefficients are kept as given: the coupling terms that moving their reference point would add
are neglected (murkit's coefficients are diagonal), which is small for offsets of a few centimetres.

Thrusters::

    thrusters:
      status: derived
      rule: "..."
      source: "..."
      model: {type: t200, reverse_ratio: 0.7, status: assumed, source: "..."}  # default model of every item
      pwm_min_us: 1100        # optional defaults of every item
      pwm_max_us: 1900
      items:
        - {name: t1, position: [0.156, 0.111, 0.085], direction: [1, -1, 0]}
        # an item may override model, pwm_min_us, pwm_max_us, status, rule, source

``model`` ``type: t200`` takes the fields of :class:`murkit.propulsion.params.PropellerMap` (table P6
defaults), ``type: pwm-static`` those of :class:`murkit.propulsion.params.StaticPwmMap`. Positions in m in the
file's body frame; directions are normalised (their signs encode propeller handedness and are kept).

Ports (named docking points)::

    ports:
      status: assumed
      source: "..."
      items:
        starboard: {position: [0, 0.169, 0], normal: [0, 1, 0]}

Overrides. :func:`load_preset` takes ``overrides``, a mapping of any preset key (but ``murkit`` and
``sign_convention``) to a value that replaces the file's, validated the same way. A bare value (no ``status``)
is recorded as ``assumed`` with source "override". Override coefficients are always positive magnitudes;
positions are in the file's body frame (shifted by ``r_g`` like the file's own).
"""

from __future__ import annotations

import dataclasses
import math
import reprlib
import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from murkit.errors import ParameterError, ScenarioError
from murkit.formats.limits import MAX_PARAMETER
from murkit.formats.yaml_io import MAX_FILE_BYTES, decode_utf8, parse_yaml_text, read_regular_file
from murkit.params.port import Port
from murkit.params.vehicle import DOF_NAMES, ModuleParams
from murkit.propulsion.params import PropellerMap, StaticPwmMap, ThrusterParams

FORMAT_VERSION = 1
"""Value of the ``murkit:`` key of preset files."""

SHIPPED_PRESETS: tuple[str, ...] = (
    "test-module",
    "sphere-thruster",
    "sphere-hull",
    "bluerov-tank",
    "bluerov-bracket",
    "bluerov2-heavy-wu2018",
    "bluerov2-heavy-benzon2022",
)
"""Names of the presets murkit ships (spec 06, 07), in the order of the spec. A contract: keep them."""

STATUSES: tuple[str, ...] = ("measured", "derived", "assumed")
WATERS: tuple[str, ...] = ("fresh", "salt", "unknown")
SIGN_CONVENTIONS: tuple[str, ...] = ("positive-magnitudes", "fossen-negative")
INERTIA_REFERENCES: tuple[str, ...] = ("com", "origin")
HYDRO_KEYS: tuple[str, ...] = ("added_mass", "linear_damping", "quadratic_damping")
THRUSTER_MODELS: dict[str, type[PropellerMap] | type[StaticPwmMap]] = {
    "t200": PropellerMap,
    "pwm-static": StaticPwmMap,
}

_REQUIRED = (
    "name",
    "description",
    "configuration",
    "water",
    "sources",
    "mass",
    "inertia",
    "added_mass",
    "linear_damping",
    "quadratic_damping",
    "r_b",
    "buoyancy",
)
_OPTIONAL = (
    "murkit",
    "notes",
    "sign_convention",
    "inertia_about",
    "r_g",
    "thrusters",
    "ports",
    "size",
    "inertia_triangle_waiver",
)
PRESET_KEYS: tuple[str, ...] = _REQUIRED + _OPTIONAL
"""Every top-level key a preset file may have."""
_NOT_OVERRIDABLE = ("murkit", "sign_convention", "inertia_triangle_waiver")
_TAG_KEYS = ("status", "rule", "source")
_OVERRIDE_SOURCE = "override"


class Provenance(NamedTuple):
    """Where one value comes from.

    Attributes
    ----------
    status : str
        ``measured``, ``derived`` or ``assumed``.
    rule : str or None
        The rule a derived value was computed by (None otherwise).
    source : str
        Citation or explanation, as text.
    """

    status: str
    rule: str | None
    source: str


class PresetSummary(NamedTuple):
    """One line of :func:`list_presets`: name, description and sources of a shipped preset."""

    name: str
    description: str
    sources: tuple[str, ...]


@dataclass(frozen=True, kw_only=True, slots=True)
class Preset:
    """A loaded, validated preset: parameters in murkit's conventions plus their provenance.

    Attributes
    ----------
    name, description, configuration : str
        As in the file.
    water : str
        ``fresh``, ``salt`` or ``unknown``: the water the source's numbers belong to (the simulated water is
        the scenario's environment).
    sources : tuple of str
        Citations.
    notes : str
        Free-text provenance remarks ("" when none).
    params : ModuleParams
        Rigid-body and hydrodynamic parameters, body origin at the CoM, positive magnitudes.
    thrusters : tuple of ThrusterParams
        Thrusters in file order, positions relative to the CoM (empty for a passive module).
    ports : mapping of str to Port
        Named docking ports, positions relative to the CoM (read-only mapping).
    size : (3,) array or None
        Hull box ``[length, width, height]``, m.
    r_g : (3,) array
        CoM offset from the file's body origin that the loader removed (zeros when the file gives none), m.
    provenance : mapping of str to Provenance
        ``(status, rule, source)`` per value: ``mass``, ``inertia``, ``added_mass.<axis>``,
        ``linear_damping.<axis>``, ``quadratic_damping.<axis>``, ``r_b``, ``buoyancy`` and, where present,
        ``r_g``, ``size``, ``thrusters.<name>``, ``thrusters.<name>.model``, ``ports.<name>`` (read-only).
    source_file : str or None
        The file it was read from.
    """

    name: str
    description: str
    configuration: str
    water: str
    sources: tuple[str, ...]
    notes: str
    params: ModuleParams
    thrusters: tuple[ThrusterParams, ...]
    ports: Mapping[str, Port]
    size: np.ndarray | None
    r_g: np.ndarray
    provenance: Mapping[str, Provenance]
    source_file: str | None


# --- reading helpers ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Where:
    """File, key prefix and provenance defaults of one group of keys (the file's, or the overrides')."""

    file: str | None
    prefix: str = ""
    override: bool = False

    def err(self, key: str, message: str) -> ParameterError:
        return ParameterError(message, file=self.file, key=self.prefix + key)


_SHORT = reprlib.Repr()
"""A bounded repr for messages (a value may be a large aliased structure)."""
_SHORT.maxlevel, _SHORT.maxlist, _SHORT.maxdict, _SHORT.maxstring, _SHORT.maxother = 2, 4, 4, 36, 36


def _describe(x: Any) -> str:
    text = _SHORT.repr(x)
    return f"{type(x).__name__} {text if len(text) < 40 else text[:37] + '...'}"


def _number(w: _Where, key: str, x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise w.err(key, f"must be a number, got {_describe(x)}")
    if isinstance(x, float) and not math.isfinite(x):
        raise w.err(key, "must be finite, got NaN or Inf")
    if abs(x) > MAX_PARAMETER:
        shown = f"{x:.3g}" if isinstance(x, float) or abs(x) < 10**300 else "over 1e300"  # huge int: no float
        raise w.err(
            key, f"magnitude {shown} is beyond the plausible {MAX_PARAMETER:g} for a preset value (SI units)"
        )
    return float(x)


def _string(w: _Where, key: str, x: Any) -> str:
    if not isinstance(x, str) or not x.strip():
        raise w.err(key, f"must be a non-empty string, got {_describe(x)}")
    return x


def _choice(w: _Where, key: str, x: Any, choices: Sequence[str]) -> str:
    if x not in choices:
        raise w.err(key, f"must be one of {', '.join(choices)}; got {x!r}")
    return str(x)


def _vector(w: _Where, key: str, x: Any, n: int) -> np.ndarray:
    if not isinstance(x, list | tuple | np.ndarray):
        raise w.err(key, f"must be a list of {n} numbers, got {_describe(x)}")
    if len(x) != n:
        raise w.err(key, f"must have {n} entries, got {len(x)}")
    return np.array([_number(w, f"{key}[{i}]", v) for i, v in enumerate(x)])


def _mapping(
    w: _Where, key: str, x: Any, allowed: Sequence[str], required: Sequence[str] = ()
) -> dict[str, Any]:
    if not isinstance(x, dict):
        raise w.err(key, f"must be a mapping, got {_describe(x)}")
    for k in x:
        if k not in allowed:
            raise w.err(f"{key}.{k}" if key else str(k), f"unknown key (allowed: {', '.join(allowed)})")
    for k in required:
        if k not in x:
            raise w.err(f"{key}.{k}" if key else k, "missing required key")
    return x


def _provenance(
    w: _Where, key: str, tags: Mapping[str, Any], defaults: Provenance | None = None
) -> Provenance:
    """Provenance from a mapping's ``status``/``rule``/``source``, falling back on the group's defaults."""
    status = tags.get("status", defaults.status if defaults else None)
    rule = tags.get("rule", defaults.rule if defaults and "status" not in tags else None)
    source = tags.get("source", defaults.source if defaults else None)
    if w.override:
        status = status if status is not None else "assumed"
        source = source if source is not None else _OVERRIDE_SOURCE
    if status is None:
        raise w.err(f"{key}.status", f"missing: every value needs a status ({', '.join(STATUSES)})")
    if status not in STATUSES:
        raise w.err(f"{key}.status", f"unknown status {status!r} (allowed: {', '.join(STATUSES)})")
    if status == "derived":
        if rule is None:
            raise w.err(f"{key}.rule", "a derived value must name the rule it was derived by")
        rule = _string(w, f"{key}.rule", rule)
    elif rule is not None:
        raise w.err(f"{key}.rule", f"'rule' is only for derived values (status here: {status})")
    if source is None:
        raise w.err(f"{key}.source", "missing: every value needs a source (text)")
    return Provenance(str(status), rule, _string(w, f"{key}.source", source))


def _bare(w: _Where, x: Any, container_key: str = "value") -> Any:
    """Wrap a bare override value (no tags) so it parses like a tagged one."""
    if w.override and not (isinstance(x, dict) and (container_key in x or "status" in x)):
        return {container_key: x}
    return x


def _tagged_scalar(w: _Where, key: str, x: Any) -> tuple[float, Provenance]:
    m = _mapping(w, key, _bare(w, x), ("value", *_TAG_KEYS), ("value",))
    return _number(w, f"{key}.value", m["value"]), _provenance(w, key, m)


def _tagged_vector(w: _Where, key: str, x: Any, n: int) -> tuple[np.ndarray, Provenance]:
    m = _mapping(w, key, _bare(w, x), ("value", *_TAG_KEYS), ("value",))
    return _vector(w, f"{key}.value", m["value"], n), _provenance(w, key, m)


def _tagged_six(w: _Where, key: str, x: Any) -> tuple[np.ndarray, dict[str, Provenance]]:
    """Read a 6-vector, as ``{value: [6], tags}`` or per axis ``{surge: ..., ..., yaw: ..., tags}``."""
    x = _bare(w, x)
    if isinstance(x, dict) and "value" in x:
        values, prov = _tagged_vector(w, key, x, 6)
        return values, {f"{key}.{axis}": prov for axis in DOF_NAMES}
    m = _mapping(w, key, x, ("value", *DOF_NAMES, *_TAG_KEYS), DOF_NAMES)
    group = {k: m[k] for k in _TAG_KEYS if k in m}
    defaults = Provenance(group.get("status"), group.get("rule"), group.get("source"))  # type: ignore[arg-type]
    values = np.zeros(6)
    provs: dict[str, Provenance] = {}
    for i, axis in enumerate(DOF_NAMES):
        entry = m[axis]
        ak = f"{key}.{axis}"
        if isinstance(entry, dict):
            entry = _mapping(w, ak, entry, ("value", *_TAG_KEYS), ("value",))
            values[i] = _number(w, f"{ak}.value", entry["value"])
            provs[ak] = _provenance(w, ak, entry, defaults)
        else:
            values[i] = _number(w, ak, entry)
            provs[ak] = _provenance(w, ak, {}, defaults)
    return values, provs


def _check_signs(w: _Where, key: str, values: np.ndarray, convention: str) -> np.ndarray:
    """Convert one hydrodynamic 6-vector to positive magnitudes, refusing entries of the wrong sign."""
    wrong = values > 0.0 if convention == "fossen-negative" else values < 0.0
    if np.any(wrong):
        axes = ", ".join(a for a, bad in zip(DOF_NAMES, wrong, strict=True) if bad)
        if convention == "fossen-negative":
            raise w.err(
                key,
                f"mixed signs: positive entries ({axes}) under 'sign_convention: fossen-negative'; write "
                "every hydrodynamic coefficient of the file as the source's negative derivative, or all as "
                "positive magnitudes with 'sign_convention: positive-magnitudes'",
            )
        if w.override:
            raise w.err(
                key, f"negative entries ({axes}): override coefficients are positive magnitudes (spec 06)"
            )
        raise w.err(
            key,
            f"negative entries ({axes}): murkit stores hydrodynamic coefficients as positive magnitudes "
            "(spec 06); if the source writes Fossen-style negative derivatives, write all of them so and set "
            "'sign_convention: fossen-negative' (mixed signs are refused)",
        )
    return -values if convention == "fossen-negative" else values


def _refuse_mixed_file_signs(w: _Where, hydro: Mapping[str, np.ndarray], convention: str) -> None:
    """Refuse a file whose hydrodynamic coefficients mix signs (checked before per-key conversion)."""
    if convention != "positive-magnitudes":
        return
    positive = [k for k, v in hydro.items() if np.any(v > 0.0)]
    negative = [k for k, v in hydro.items() if np.any(v < 0.0)]
    if positive and negative:
        raise w.err(
            negative[0],
            f"mixed signs: '{negative[0]}' has negative entries while '{positive[0]}' has positive ones; a "
            "file writes all hydrodynamic coefficients either as positive magnitudes (the default) or all as "
            "Fossen-style negative derivatives ('sign_convention: fossen-negative')",
        )


def _buoyancy(w: _Where, key: str, x: Any) -> tuple[float | None, Provenance]:
    m = _mapping(w, key, x, ("volume", "neutral", *_TAG_KEYS))
    if ("volume" in m) == ("neutral" in m):
        raise w.err(key, "give exactly one of 'volume' (m^3) or 'neutral: true'")
    prov = _provenance(w, key, m)
    if "neutral" in m:
        if m["neutral"] is not True:
            raise w.err(f"{key}.neutral", f"must be true (or give 'volume'), got {_describe(m['neutral'])}")
        return None, prov
    volume = _number(w, f"{key}.volume", m["volume"])
    if volume <= 0.0:
        raise w.err(f"{key}.volume", f"must be positive, got {volume}")
    return volume, prov


def _thruster_model(w: _Where, key: str, x: Any) -> tuple[PropellerMap | StaticPwmMap, dict[str, Any]]:
    if not isinstance(x, dict):
        raise w.err(key, f"must be a mapping with 'type' ({', '.join(THRUSTER_MODELS)}), got {_describe(x)}")
    kind = _choice(w, f"{key}.type", x.get("type"), tuple(THRUSTER_MODELS))
    cls = THRUSTER_MODELS[kind]
    fields = tuple(f.name for f in dataclasses.fields(cls))
    _mapping(w, key, x, ("type", *fields, *_TAG_KEYS))
    kwargs = {k: _number(w, f"{key}.{k}", v) for k, v in x.items() if k in fields}
    try:
        model = cls(**kwargs)
    except ParameterError as err:
        raise err.with_context(file=w.file, key_prefix=w.prefix + key) from None
    return model, {k: x[k] for k in _TAG_KEYS if k in x}


def _thrusters(w: _Where, key: str, x: Any) -> tuple[tuple[ThrusterParams, ...], dict[str, Provenance]]:
    x = _bare(w, x, "items")
    group_keys = ("items", "model", "pwm_min_us", "pwm_max_us", *_TAG_KEYS)
    m = _mapping(w, key, x, group_keys, ("items", "model") if not w.override else ("items",))
    group = _provenance(w, key, m)
    items = m["items"]
    if not isinstance(items, list) or not items:
        raise w.err(f"{key}.items", "must be a non-empty list of thrusters")
    default_model: tuple[PropellerMap | StaticPwmMap, dict[str, Any]] | None = None
    if "model" in m:
        default_model = _thruster_model(w, f"{key}.model", m["model"])
    out: list[ThrusterParams] = []
    provs: dict[str, Provenance] = {}
    item_keys = ("name", "position", "direction", "model", "pwm_min_us", "pwm_max_us", *_TAG_KEYS)
    for i, raw in enumerate(items):
        ik = f"{key}.items[{i}]"
        item = _mapping(w, ik, raw, item_keys, ("name", "position", "direction"))
        name = _string(w, f"{ik}.name", item["name"])
        if any(t.name == name for t in out):
            raise w.err(f"{ik}.name", f"duplicate thruster name {name!r}")
        if "model" in item:
            model, model_tags = _thruster_model(w, f"{ik}.model", item["model"])
        elif default_model is not None:
            model, model_tags = default_model
        else:
            raise w.err(f"{ik}.model", "missing: give 'model' here or for all thrusters")
        pwm = {
            k: _number(w, f"{ik}.{k}", item.get(k, m.get(k)))
            for k in ("pwm_min_us", "pwm_max_us")
            if k in item or k in m
        }
        try:
            thruster = ThrusterParams(
                name=name,
                position=_vector(w, f"{ik}.position", item["position"], 3),
                direction=_vector(w, f"{ik}.direction", item["direction"], 3),
                model=model,
                **pwm,
            )
        except ParameterError as err:
            raise err.with_context(file=w.file, key_prefix=w.prefix + ik) from None
        out.append(thruster)
        provs[f"thrusters.{name}"] = _provenance(w, ik, item, group)
        provs[f"thrusters.{name}.model"] = _provenance(w, f"{ik}.model", model_tags, group)
    return tuple(out), provs


def _ports(w: _Where, key: str, x: Any) -> tuple[dict[str, Port], dict[str, Provenance]]:
    if w.override and isinstance(x, dict) and not set(x) <= {"items", *_TAG_KEYS}:
        x = {"items": x}
    m = _mapping(w, key, x, ("items", *_TAG_KEYS), ("items",))
    group = _provenance(w, key, m)
    items = m["items"]
    if not isinstance(items, dict) or not items:
        raise w.err(f"{key}.items", "must be a non-empty mapping of port name to {position, normal}")
    ports: dict[str, Port] = {}
    provs: dict[str, Provenance] = {}
    for name, raw in items.items():
        pk = f"{key}.items.{name}"
        item = _mapping(w, pk, raw, ("position", "normal", *_TAG_KEYS), ("position", "normal"))
        normal = _vector(w, f"{pk}.normal", item["normal"], 3)
        length = float(np.linalg.norm(normal))
        if length < 1e-9:
            raise w.err(f"{pk}.normal", "must not be the zero vector")
        name = _string(w, pk, name)
        ports[name] = Port(
            name=name, position=_vector(w, f"{pk}.position", item["position"], 3), normal=normal / length
        )
        provs[f"ports.{name}"] = _provenance(w, pk, item, group)
    return ports, provs


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


# --- building a preset --------------------------------------------------------------------------------------


def preset_from_dict(
    data: Any,
    *,
    source_file: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    overrides_file: str | None = None,
    require_version: bool = False,
) -> Preset:
    """Validate a preset given as a mapping (a parsed file, or a scenario's inline ``params:``).

    Parameters
    ----------
    data : mapping
        The preset's keys (see the module docstring).
    source_file : str, optional
        Named in error messages and kept as :attr:`Preset.source_file`.
    overrides : mapping, optional
        Preset keys whose values replace those of ``data`` (validated the same way; bare values allowed).
    overrides_file : str, optional
        The file the overrides come from (a scenario), named in their error messages.
    require_version : bool
        Refuse data without ``murkit: 1`` (files must have it; inline parameters need not).

    Returns
    -------
    Preset

    Raises
    ------
    ParameterError
        Naming the file, the key and what is wrong.
    """
    fw = _Where(source_file)
    ow = _Where(overrides_file or source_file, prefix="overrides.", override=True)
    data = _mapping(fw, "", data, PRESET_KEYS)
    if require_version and "murkit" not in data:
        raise fw.err("murkit", f"missing required key: preset files start with 'murkit: {FORMAT_VERSION}'")
    if "murkit" in data and (isinstance(data["murkit"], bool) or data["murkit"] != FORMAT_VERSION):
        raise fw.err(
            "murkit", f"unsupported format version {data['murkit']!r} (this murkit reads {FORMAT_VERSION})"
        )
    overrides = dict(overrides or {})
    for k in overrides:
        if k not in PRESET_KEYS:
            raise ow.err(str(k), f"unknown preset key (allowed: {', '.join(PRESET_KEYS)})")
        if k in _NOT_OVERRIDABLE:
            raise ow.err(str(k), "cannot be overridden")
    merged: dict[str, tuple[Any, _Where]] = {k: (v, fw) for k, v in data.items()}
    merged.update({k: (v, ow) for k, v in overrides.items()})
    for k in _REQUIRED:
        if k not in merged:
            raise fw.err(k, "missing required key")

    def get(k: str) -> tuple[Any, _Where]:
        return merged[k]

    name = _string(get("name")[1], "name", get("name")[0])
    text = {k: _string(get(k)[1], k, get(k)[0]) for k in ("description", "configuration")}
    water = _choice(get("water")[1], "water", get("water")[0], WATERS)
    raw_sources, sw = get("sources")
    if not isinstance(raw_sources, list) or not raw_sources:
        raise sw.err("sources", "must be a non-empty list of citations (text)")
    sources = tuple(_string(sw, f"sources[{i}]", s) for i, s in enumerate(raw_sources))
    notes = _string(get("notes")[1], "notes", get("notes")[0]) if "notes" in merged else ""
    convention = _choice(
        fw, "sign_convention", data.get("sign_convention", SIGN_CONVENTIONS[0]), SIGN_CONVENTIONS
    )
    waiver = None
    if "inertia_triangle_waiver" in data:
        waiver = _string(fw, "inertia_triangle_waiver", data["inertia_triangle_waiver"])
    inertia_about = "com"
    if "inertia_about" in merged:
        inertia_about = _choice(
            get("inertia_about")[1], "inertia_about", get("inertia_about")[0], INERTIA_REFERENCES
        )

    provenance: dict[str, Provenance] = {}
    mass, provenance["mass"] = _tagged_scalar(get("mass")[1], "mass", get("mass")[0])
    if mass <= 0.0:
        raise get("mass")[1].err("mass.value", f"must be positive, got {mass}")
    raw_inertia, iw = get("inertia")
    im = _mapping(iw, "inertia", _bare(iw, raw_inertia), ("value", *_TAG_KEYS), ("value",))
    provenance["inertia"] = _provenance(iw, "inertia", im)
    value = im["value"]
    if isinstance(value, list) and value and all(isinstance(row, list) for row in value):
        if len(value) != 3:
            raise iw.err("inertia.value", f"a matrix must have 3 rows, got {len(value)}")
        inertia = np.array([_vector(iw, f"inertia.value[{i}]", row, 3) for i, row in enumerate(value)])
    else:
        inertia = np.diag(_vector(iw, "inertia.value", value, 3))

    hydro: dict[str, np.ndarray] = {}
    for k in HYDRO_KEYS:
        hydro[k], provs = _tagged_six(get(k)[1], k, get(k)[0])
        provenance.update(provs)
    _refuse_mixed_file_signs(fw, {k: v for k, v in hydro.items() if get(k)[1] is fw}, convention)
    for k in HYDRO_KEYS:
        w = get(k)[1]
        hydro[k] = _check_signs(w, k, hydro[k], convention if w is fw else SIGN_CONVENTIONS[0])

    r_b, provenance["r_b"] = _tagged_vector(get("r_b")[1], "r_b", get("r_b")[0], 3)
    volume, provenance["buoyancy"] = _buoyancy(get("buoyancy")[1], "buoyancy", get("buoyancy")[0])
    r_g = np.zeros(3)
    if "r_g" in merged:
        r_g, provenance["r_g"] = _tagged_vector(get("r_g")[1], "r_g", get("r_g")[0], 3)
    size = None
    if "size" in merged:
        size, provenance["size"] = _tagged_vector(get("size")[1], "size", get("size")[0], 3)
        if np.any(size <= 0.0):
            raise get("size")[1].err("size.value", f"entries must be positive, got {size.tolist()}")
    thrusters: tuple[ThrusterParams, ...] = ()
    if "thrusters" in merged:
        thrusters, provs = _thrusters(get("thrusters")[1], "thrusters", get("thrusters")[0])
        provenance.update(provs)
    ports: dict[str, Port] = {}
    if "ports" in merged:
        ports, provs = _ports(get("ports")[1], "ports", get("ports")[0])
        provenance.update(provs)

    # Move the body origin to the CoM (module docstring, "Body origin").
    if inertia_about == "origin":
        inertia = inertia - mass * (float(r_g @ r_g) * np.eye(3) - np.outer(r_g, r_g))
    thrusters = tuple(dataclasses.replace(t, position=t.position - r_g) for t in thrusters)
    ports = {
        n: dataclasses.replace(p, position=_frozen(p.position - r_g), normal=_frozen(p.normal))
        for n, p in ports.items()
    }

    try:
        params = ModuleParams(
            mass=mass,
            inertia=inertia,
            added_mass=hydro["added_mass"],
            linear_damping=hydro["linear_damping"],
            quadratic_damping=hydro["quadratic_damping"],
            r_b=r_b - r_g,
            volume=volume,
            rigid_body_inertia=waiver is None,
        )
    except ParameterError as err:
        where = get(err.key)[1] if err.key in merged else fw
        raise err.with_context(file=where.file, key_prefix=where.prefix.rstrip(".") or None) from None
    return Preset(
        name=name,
        description=text["description"],
        configuration=text["configuration"],
        water=water,
        sources=sources,
        notes=notes,
        params=params,
        thrusters=thrusters,
        ports=types.MappingProxyType(ports),
        size=None if size is None else _frozen(size),
        r_g=_frozen(r_g),
        provenance=types.MappingProxyType(provenance),
        source_file=source_file,
    )


def read_yaml(text: str, *, file: str | None = None) -> Any:
    """Parse preset YAML text under the rules of :func:`murkit.formats.yaml_io.parse_yaml_text`.

    YAML 1.2 core schema; tags, merge keys, duplicate keys, NaN, infinities, deep nesting and oversized
    documents are refused. Anchors and aliases are accepted (YAML dumpers write them for shared values), each
    alias counted at its expanded size, so an alias bomb is refused before it is built. A leading byte-order
    mark is dropped.

    Parameters
    ----------
    text : str
        The document.
    file : str, optional
        Named in error messages.

    Returns
    -------
    object
        The parsed document (mappings as dict, sequences as list).

    Raises
    ------
    ParameterError
        With the line (and the dotted key where there is one) of what is refused.
    """
    try:
        return parse_yaml_text(text.removeprefix("\ufeff"), file=file, document="preset files", aliases=True)
    except ScenarioError as err:
        raise ParameterError(err.message, file=err.file, key=err.key) from None


def _shipped_dir() -> Any:
    return resources.files("murkit.params").joinpath("presets")


def _is_path(name_or_path: str | Path) -> bool:
    if isinstance(name_or_path, Path):
        return True
    return name_or_path.endswith((".yaml", ".yml")) or "/" in name_or_path or "\\" in name_or_path


def load_preset(
    name_or_path: str | Path,
    *,
    overrides: Mapping[str, Any] | None = None,
    overrides_file: str | None = None,
) -> Preset:
    """Load and validate a shipped preset by name, or a preset file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped preset's name (:data:`SHIPPED_PRESETS`) or a path to a ``.yaml`` file.
    overrides : mapping, optional
        Preset keys replacing the file's (e.g. ``{"added_mass": [0, 0, 0, 0, 0, 0]}``), validated the same
        way.
    overrides_file : str, optional
        Where the overrides come from (a scenario file), named in their error messages.

    Returns
    -------
    Preset

    Raises
    ------
    ParameterError
        Unknown name (the message lists the shipped ones), a path that is missing, not a regular file (a
        folder, a device, a FIFO) or larger than :data:`~murkit.formats.yaml_io.MAX_FILE_BYTES`, text that is
        not UTF-8, invalid or refused YAML (with its line and key), or any invalid value (naming the file and
        key).
    """
    if _is_path(name_or_path):
        path = Path(name_or_path)
        file = str(path)
        raw = read_regular_file(
            path, file=file, max_bytes=MAX_FILE_BYTES, error=ParameterError, what="preset file"
        )
        text = decode_utf8(raw, file=file, error=ParameterError)
    else:
        name = str(name_or_path)
        if name not in SHIPPED_PRESETS:
            raise ParameterError(
                f"unknown preset '{name}'; shipped presets are: {', '.join(SHIPPED_PRESETS)} "
                "(or give the path of a .yaml preset file)",
                key="preset",
            )
        resource = _shipped_dir().joinpath(f"{name}.yaml")
        file = str(resource)
        text = resource.read_text(encoding="utf-8")
    data = read_yaml(text, file=file)
    return preset_from_dict(
        data, source_file=file, overrides=overrides, overrides_file=overrides_file, require_version=True
    )


def template_path() -> Path:
    """Path of ``TEMPLATE.yaml``, the documented template for a user's own vehicle (spec 07 item 4)."""
    return Path(str(_shipped_dir().joinpath("TEMPLATE.yaml")))


def list_presets() -> list[PresetSummary]:
    """Name, description and sources of every shipped preset, in :data:`SHIPPED_PRESETS` order.

    Returns
    -------
    list of PresetSummary
        ``(name, description, sources)`` tuples; each preset is loaded (and so validated) on the way.
    """
    out = []
    for name in SHIPPED_PRESETS:
        preset = load_preset(name)
        out.append(PresetSummary(preset.name, preset.description, preset.sources))
    return out
