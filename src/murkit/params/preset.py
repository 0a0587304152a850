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
    nominal_voltage           # optional, tagged: the battery's nominal supply voltage, V (issue 16)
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

import copy
import dataclasses
import functools
import types
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

import numpy as np

from murkit.errors import ParameterError, ScenarioError
from murkit.formats.yaml_io import MAX_FILE_BYTES, decode_utf8, parse_yaml_text, read_regular_file
from murkit.params import preset_fields as pf
from murkit.params.port import Port
from murkit.params.preset_fields import STATUSES as STATUSES
from murkit.params.preset_fields import THRUSTER_MODELS as THRUSTER_MODELS
from murkit.params.preset_fields import Provenance as Provenance
from murkit.params.vehicle import ModuleParams
from murkit.propulsion.params import ThrusterParams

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

WATERS: tuple[str, ...] = ("fresh", "salt", "unknown")
SIGN_CONVENTIONS: tuple[str, ...] = ("positive-magnitudes", "fossen-negative")
INERTIA_REFERENCES: tuple[str, ...] = ("com", "origin")
HYDRO_KEYS: tuple[str, ...] = ("added_mass", "linear_damping", "quadratic_damping")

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
    "nominal_voltage",
    "inertia_triangle_waiver",
)
PRESET_KEYS: tuple[str, ...] = _REQUIRED + _OPTIONAL
"""Every top-level key a preset file may have."""
_T = TypeVar("_T")
_NOT_OVERRIDABLE = ("murkit", "sign_convention", "inertia_triangle_waiver")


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
    nominal_voltage_V : float or None
        Nominal supply (battery) voltage of the module, V: the default ``battery_voltage`` of a scenario
        (None: the nominal voltage of its thrust maps, where they depend on voltage; the source's laws do not).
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
    nominal_voltage_V: float | None = None


@dataclass(frozen=True)
class _Keys:
    """A preset's keys after the overrides: each value with the group (file or overrides) it came from."""

    values: Mapping[str, tuple[Any, pf.Where]]
    data: Mapping[str, Any]
    """The file's own keys (``sign_convention`` and the waiver are read from the file only)."""
    file: pf.Where
    """The file's group (overrides have their own)."""

    def __contains__(self, key: object) -> bool:
        return key in self.values

    def where(self, key: str | None) -> pf.Where:
        """The group ``key`` came from."""
        assert key is not None
        return self.values[key][1]

    def read(self, key: str, reader: Callable[..., _T], *args: Any) -> _T:
        """``reader(where, key, value, *args)`` on the value of ``key``."""
        value, where = self.values[key]
        return reader(where, key, value, *args)


def _merge(
    data: Any, overrides: Mapping[str, Any] | None, fw: pf.Where, ow: pf.Where, require_version: bool
) -> _Keys:
    """The file's keys (known keys, its format version) replaced by the overrides (overridable keys only)."""
    data = pf.mapping(fw, "", data, PRESET_KEYS)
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
    merged: dict[str, tuple[Any, pf.Where]] = {k: (v, fw) for k, v in data.items()}
    merged.update({k: (v, ow) for k, v in overrides.items()})
    for k in _REQUIRED:
        if k not in merged:
            raise fw.err(k, "missing required key")
    return _Keys(merged, data, fw)


def _text_keys(keys: _Keys) -> dict[str, Any]:
    """The descriptive keys: name, description, configuration, water, sources (at least one), notes."""
    text: dict[str, Any] = {k: keys.read(k, pf.string) for k in ("name", "description", "configuration")}
    text["water"] = keys.read("water", pf.choice, WATERS)
    raw_sources, sw = keys.values["sources"]
    if not isinstance(raw_sources, list) or not raw_sources:
        raise sw.err("sources", "must be a non-empty list of citations (text)")
    text["sources"] = tuple(pf.string(sw, f"sources[{i}]", s) for i, s in enumerate(raw_sources))
    text["notes"] = keys.read("notes", pf.string) if "notes" in keys else ""
    return text


def _rigid_body(keys: _Keys, provenance: dict[str, Provenance]) -> tuple[float, np.ndarray]:
    """Mass (positive, kg) and inertia (3 diagonal entries or a 3x3 matrix, kg m^2), tagged."""
    mass, provenance["mass"] = keys.read("mass", pf.tagged_scalar)
    if mass <= 0.0:
        raise keys.where("mass").err("mass.value", f"must be positive, got {mass}")
    raw_inertia, iw = keys.values["inertia"]
    im = pf.mapping(iw, "inertia", pf.bare(iw, raw_inertia), ("value", *pf.TAG_KEYS), ("value",))
    provenance["inertia"] = pf.provenance(iw, "inertia", im)
    value = im["value"]
    if isinstance(value, list) and value and all(isinstance(row, list) for row in value):
        if len(value) != 3:
            raise iw.err("inertia.value", f"a matrix must have 3 rows, got {len(value)}")
        return mass, np.array([pf.vector(iw, f"inertia.value[{i}]", row, 3) for i, row in enumerate(value)])
    return mass, np.diag(pf.vector(iw, "inertia.value", value, 3))


def _hydrodynamics(keys: _Keys, convention: str, provenance: dict[str, Provenance]) -> dict[str, np.ndarray]:
    """The hydrodynamic 6-vectors as positive magnitudes; the file's must share the declared sign convention."""
    hydro: dict[str, np.ndarray] = {}
    for k in HYDRO_KEYS:
        hydro[k], provs = keys.read(k, pf.tagged_six)
        provenance.update(provs)
    fw = keys.file
    pf.refuse_mixed_file_signs(fw, {k: v for k, v in hydro.items() if keys.where(k) is fw}, convention)
    for k in HYDRO_KEYS:
        w = keys.where(k)
        hydro[k] = pf.check_signs(w, k, hydro[k], convention if w is fw else SIGN_CONVENTIONS[0])
    return hydro


def _geometry(
    keys: _Keys, provenance: dict[str, Provenance]
) -> tuple[np.ndarray, float | None, np.ndarray, np.ndarray | None]:
    """Centre of buoyancy (m), buoyancy (volume m^3, or None: neutral), CoM offset r_g (m), hull box (m)."""
    r_b, provenance["r_b"] = keys.read("r_b", pf.tagged_vector, 3)
    volume, provenance["buoyancy"] = keys.read("buoyancy", pf.buoyancy)
    r_g = np.zeros(3)
    if "r_g" in keys:
        r_g, provenance["r_g"] = keys.read("r_g", pf.tagged_vector, 3)
    size = None
    if "size" in keys:
        size, provenance["size"] = keys.read("size", pf.tagged_vector, 3)
        if np.any(size <= 0.0):
            raise keys.where("size").err("size.value", f"entries must be positive, got {size.tolist()}")
    return r_b, volume, r_g, size


def _equipment(
    keys: _Keys, provenance: dict[str, Provenance]
) -> tuple[tuple[ThrusterParams, ...], dict[str, Port]]:
    """Thrusters and docking ports (none when the keys are absent), in the file's body frame."""
    thrusters: tuple[ThrusterParams, ...] = ()
    if "thrusters" in keys:
        thrusters, provs = keys.read("thrusters", pf.thrusters)
        provenance.update(provs)
    ports: dict[str, Port] = {}
    if "ports" in keys:
        ports, port_provs = keys.read("ports", pf.ports)
        provenance.update(port_provs)
    return thrusters, ports


def _nominal_voltage(keys: _Keys, provenance: dict[str, Provenance]) -> float | None:
    """The optional ``nominal_voltage`` (V, positive and at most 1000 V: a battery, not a grid), tagged."""
    if "nominal_voltage" not in keys:
        return None
    value, provenance["nominal_voltage"] = keys.read("nominal_voltage", pf.tagged_scalar)
    if not 0.0 < value <= 1000.0:
        raise keys.where("nominal_voltage").err(
            "nominal_voltage.value", f"must be a battery voltage in (0, 1000] V, got {value:g}"
        )
    return value


def _module_params(
    keys: _Keys,
    mass: float,
    inertia: np.ndarray,
    hydro: Mapping[str, np.ndarray],
    r_b: np.ndarray,
    volume: float | None,
    *,
    rigid: bool,
) -> ModuleParams:
    """The ModuleParams (about the CoM); its own refusals are named at the key of the group they come from."""
    try:
        return ModuleParams(
            mass=mass,
            inertia=inertia,
            added_mass=hydro["added_mass"],
            linear_damping=hydro["linear_damping"],
            quadratic_damping=hydro["quadratic_damping"],
            r_b=r_b,
            volume=volume,
            rigid_body_inertia=rigid,
        )
    except ParameterError as err:
        where = keys.where(err.key) if err.key in keys else keys.file
        raise err.with_context(file=where.file, key_prefix=where.prefix.rstrip(".") or None) from None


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
    fw = pf.Where(source_file)
    ow = pf.Where(overrides_file or source_file, prefix="overrides.", override=True)
    keys = _merge(data, overrides, fw, ow, require_version)
    text = _text_keys(keys)
    convention = pf.choice(
        fw, "sign_convention", keys.data.get("sign_convention", SIGN_CONVENTIONS[0]), SIGN_CONVENTIONS
    )
    waiver = None
    if "inertia_triangle_waiver" in keys.data:
        waiver = pf.string(fw, "inertia_triangle_waiver", keys.data["inertia_triangle_waiver"])
    inertia_about = (
        keys.read("inertia_about", pf.choice, INERTIA_REFERENCES) if "inertia_about" in keys else "com"
    )
    provenance: dict[str, Provenance] = {}
    mass, inertia = _rigid_body(keys, provenance)
    hydro = _hydrodynamics(keys, convention, provenance)
    r_b, volume, r_g, size = _geometry(keys, provenance)
    thrusters, ports = _equipment(keys, provenance)
    nominal_voltage = _nominal_voltage(keys, provenance)

    # Move the body origin to the CoM (module docstring, "Body origin").
    if inertia_about == "origin":
        inertia = inertia - mass * (float(r_g @ r_g) * np.eye(3) - np.outer(r_g, r_g))
    params = _module_params(keys, mass, inertia, hydro, r_b - r_g, volume, rigid=waiver is None)
    return Preset(
        **text,
        params=params,
        thrusters=tuple(dataclasses.replace(t, position=t.position - r_g) for t in thrusters),
        ports=types.MappingProxyType(
            {
                n: dataclasses.replace(p, position=pf.frozen(p.position - r_g), normal=pf.frozen(p.normal))
                for n, p in ports.items()
            }
        ),
        size=None if size is None else pf.frozen(size),
        r_g=pf.frozen(r_g),
        provenance=types.MappingProxyType(provenance),
        source_file=source_file,
        nominal_voltage_V=nominal_voltage,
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
    return copy.deepcopy(_parsed(text.removeprefix("\ufeff"), file))


@functools.lru_cache(maxsize=16)
def _parsed(text: str, file: str | None) -> Any:
    """The parse of a preset text, kept (callers get a deep copy; refusals are raised, never kept).

    A scenario of N modules of one preset parses that preset once: ruamel's parser takes ~40 ms for a BlueROV
    preset, more than the rest of building a module.
    """
    try:
        return parse_yaml_text(text, file=file, document="preset files", aliases=True)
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
