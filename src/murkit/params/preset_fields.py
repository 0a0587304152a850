"""Reading the values of a preset file: numbers, vectors and mappings checked at their key, with provenance.

The helpers of :mod:`murkit.params.preset` (internal to the loader): each reads one kind of value from the
parsed document, refuses what is wrong with a :class:`~murkit.errors.ParameterError` naming the file and the
dotted key, and returns it in murkit's conventions with its :class:`Provenance`. A :class:`Where` says which
file (the preset's, or the scenario's for overrides) and key prefix the value belongs to; overrides may be bare
values (no ``status``), recorded as ``assumed`` with source "override".
"""

from __future__ import annotations

import dataclasses
import math
import reprlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from murkit.errors import ParameterError
from murkit.formats.limits import MAX_PARAMETER
from murkit.params.port import Port
from murkit.params.vehicle import DOF_NAMES
from murkit.propulsion.params import PropellerMap, StaticPwmMap, ThrusterParams
from murkit.propulsion.power_law import PowerLawMap

STATUSES: tuple[str, ...] = ("measured", "derived", "assumed")
"""Provenance statuses: stated by the source, computed by a named rule, or murkit's working assumption."""
THRUSTER_MODELS: dict[str, type[PropellerMap] | type[StaticPwmMap] | type[PowerLawMap]] = {
    "t200": PropellerMap,
    "pwm-static": StaticPwmMap,
    "power-law": PowerLawMap,
}
"""Thrust-map models by their ``type:`` name; their fields are the keys of ``model:``."""
TAG_KEYS = ("status", "rule", "source")
"""The provenance keys of a tagged value."""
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


@dataclass(frozen=True)
class Where:
    """File, key prefix and provenance defaults of one group of keys (the file's, or the overrides')."""

    file: str | None
    prefix: str = ""
    override: bool = False

    def err(self, key: str, message: str) -> ParameterError:
        """A ParameterError at ``key`` (under this group's prefix) of this group's file."""
        return ParameterError(message, file=self.file, key=self.prefix + key)


_SHORT = reprlib.Repr()
"""A bounded repr for messages (a value may be a large aliased structure)."""
_SHORT.maxlevel, _SHORT.maxlist, _SHORT.maxdict, _SHORT.maxstring, _SHORT.maxother = 2, 4, 4, 36, 36


def describe(x: Any) -> str:
    """Type and a bounded repr of a value, for messages."""
    text = _SHORT.repr(x)
    return f"{type(x).__name__} {text if len(text) < 40 else text[:37] + '...'}"


def number(w: Where, key: str, x: Any) -> float:
    """A finite number (not a bool) within :data:`~murkit.formats.limits.MAX_PARAMETER` in magnitude."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise w.err(key, f"must be a number, got {describe(x)}")
    if isinstance(x, float) and not math.isfinite(x):
        raise w.err(key, "must be finite, got NaN or Inf")
    if abs(x) > MAX_PARAMETER:
        shown = f"{x:.3g}" if isinstance(x, float) or abs(x) < 10**300 else "over 1e300"  # huge int: no float
        raise w.err(
            key, f"magnitude {shown} is beyond the plausible {MAX_PARAMETER:g} for a preset value (SI units)"
        )
    return float(x)


def string(w: Where, key: str, x: Any) -> str:
    """A non-empty string."""
    if not isinstance(x, str) or not x.strip():
        raise w.err(key, f"must be a non-empty string, got {describe(x)}")
    return x


def choice(w: Where, key: str, x: Any, choices: Sequence[str]) -> str:
    """One of ``choices``."""
    if x not in choices:
        raise w.err(key, f"must be one of {', '.join(choices)}; got {x!r}")
    return str(x)


def vector(w: Where, key: str, x: Any, n: int) -> np.ndarray:
    """A list of ``n`` numbers (each checked by :func:`number`)."""
    if not isinstance(x, list | tuple | np.ndarray):
        raise w.err(key, f"must be a list of {n} numbers, got {describe(x)}")
    if len(x) != n:
        raise w.err(key, f"must have {n} entries, got {len(x)}")
    return np.array([number(w, f"{key}[{i}]", v) for i, v in enumerate(x)])


def mapping(
    w: Where, key: str, x: Any, allowed: Sequence[str], required: Sequence[str] = ()
) -> dict[str, Any]:
    """A mapping whose keys are all ``allowed`` and include every ``required`` one."""
    if not isinstance(x, dict):
        raise w.err(key, f"must be a mapping, got {describe(x)}")
    for k in x:
        if k not in allowed:
            raise w.err(f"{key}.{k}" if key else str(k), f"unknown key (allowed: {', '.join(allowed)})")
    for k in required:
        if k not in x:
            raise w.err(f"{key}.{k}" if key else k, "missing required key")
    return x


def provenance(w: Where, key: str, tags: Mapping[str, Any], defaults: Provenance | None = None) -> Provenance:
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
        rule = string(w, f"{key}.rule", rule)
    elif rule is not None:
        raise w.err(f"{key}.rule", f"'rule' is only for derived values (status here: {status})")
    if source is None:
        raise w.err(f"{key}.source", "missing: every value needs a source (text)")
    return Provenance(str(status), rule, string(w, f"{key}.source", source))


def bare(w: Where, x: Any, container_key: str = "value") -> Any:
    """Wrap a bare override value (no tags) so it parses like a tagged one."""
    if w.override and not (isinstance(x, dict) and (container_key in x or "status" in x)):
        return {container_key: x}
    return x


def tagged_scalar(w: Where, key: str, x: Any) -> tuple[float, Provenance]:
    """A number as ``{value, status, rule, source}``."""
    m = mapping(w, key, bare(w, x), ("value", *TAG_KEYS), ("value",))
    return number(w, f"{key}.value", m["value"]), provenance(w, key, m)


def tagged_vector(w: Where, key: str, x: Any, n: int) -> tuple[np.ndarray, Provenance]:
    """A vector of ``n`` numbers as ``{value, status, rule, source}``."""
    m = mapping(w, key, bare(w, x), ("value", *TAG_KEYS), ("value",))
    return vector(w, f"{key}.value", m["value"], n), provenance(w, key, m)


def tagged_six(w: Where, key: str, x: Any) -> tuple[np.ndarray, dict[str, Provenance]]:
    """Read a 6-vector, as ``{value: [6], tags}`` or per axis ``{surge: ..., ..., yaw: ..., tags}``."""
    x = bare(w, x)
    if isinstance(x, dict) and "value" in x:
        values, prov = tagged_vector(w, key, x, 6)
        return values, {f"{key}.{axis}": prov for axis in DOF_NAMES}
    m = mapping(w, key, x, ("value", *DOF_NAMES, *TAG_KEYS), DOF_NAMES)
    group = {k: m[k] for k in TAG_KEYS if k in m}
    defaults = Provenance(group.get("status"), group.get("rule"), group.get("source"))  # type: ignore[arg-type]
    values = np.zeros(6)
    provs: dict[str, Provenance] = {}
    for i, axis in enumerate(DOF_NAMES):
        entry = m[axis]
        ak = f"{key}.{axis}"
        if isinstance(entry, dict):
            entry = mapping(w, ak, entry, ("value", *TAG_KEYS), ("value",))
            values[i] = number(w, f"{ak}.value", entry["value"])
            provs[ak] = provenance(w, ak, entry, defaults)
        else:
            values[i] = number(w, ak, entry)
            provs[ak] = provenance(w, ak, {}, defaults)
    return values, provs


def check_signs(w: Where, key: str, values: np.ndarray, convention: str) -> np.ndarray:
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


def refuse_mixed_file_signs(w: Where, hydro: Mapping[str, np.ndarray], convention: str) -> None:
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


def buoyancy(w: Where, key: str, x: Any) -> tuple[float | None, Provenance]:
    """``{volume: V}`` (m^3, positive) or ``{neutral: true}`` (returned as None), tagged."""
    m = mapping(w, key, x, ("volume", "neutral", *TAG_KEYS))
    if ("volume" in m) == ("neutral" in m):
        raise w.err(key, "give exactly one of 'volume' (m^3) or 'neutral: true'")
    prov = provenance(w, key, m)
    if "neutral" in m:
        if m["neutral"] is not True:
            raise w.err(f"{key}.neutral", f"must be true (or give 'volume'), got {describe(m['neutral'])}")
        return None, prov
    volume = number(w, f"{key}.volume", m["volume"])
    if volume <= 0.0:
        raise w.err(f"{key}.volume", f"must be positive, got {volume}")
    return volume, prov


def thruster_model(
    w: Where, key: str, x: Any
) -> tuple[PropellerMap | StaticPwmMap | PowerLawMap, dict[str, Any]]:
    """A thrust-map model ``{type, <fields of its dataclass>}`` and the provenance tags written on it."""
    if not isinstance(x, dict):
        raise w.err(key, f"must be a mapping with 'type' ({', '.join(THRUSTER_MODELS)}), got {describe(x)}")
    kind = choice(w, f"{key}.type", x.get("type"), tuple(THRUSTER_MODELS))
    cls = THRUSTER_MODELS[kind]
    fields = tuple(f.name for f in dataclasses.fields(cls))
    mapping(w, key, x, ("type", *fields, *TAG_KEYS))
    kwargs = {k: number(w, f"{key}.{k}", v) for k, v in x.items() if k in fields}
    try:
        model = cls(**kwargs)
    except ParameterError as err:
        raise err.with_context(file=w.file, key_prefix=w.prefix + key) from None
    return model, {k: x[k] for k in TAG_KEYS if k in x}


def thrusters(w: Where, key: str, x: Any) -> tuple[tuple[ThrusterParams, ...], dict[str, Provenance]]:
    """The ``thrusters:`` group: items with names, positions, directions, models and PWM ranges, tagged."""
    x = bare(w, x, "items")
    group_keys = ("items", "model", "pwm_min_us", "pwm_max_us", *TAG_KEYS)
    m = mapping(w, key, x, group_keys, ("items", "model") if not w.override else ("items",))
    group = provenance(w, key, m)
    items = m["items"]
    if not isinstance(items, list) or not items:
        raise w.err(f"{key}.items", "must be a non-empty list of thrusters")
    default_model: tuple[PropellerMap | StaticPwmMap | PowerLawMap, dict[str, Any]] | None = None
    if "model" in m:
        default_model = thruster_model(w, f"{key}.model", m["model"])
    out: list[ThrusterParams] = []
    provs: dict[str, Provenance] = {}
    item_keys = ("name", "position", "direction", "model", "pwm_min_us", "pwm_max_us", *TAG_KEYS)
    for i, raw in enumerate(items):
        ik = f"{key}.items[{i}]"
        item = mapping(w, ik, raw, item_keys, ("name", "position", "direction"))
        name = string(w, f"{ik}.name", item["name"])
        if any(t.name == name for t in out):
            raise w.err(f"{ik}.name", f"duplicate thruster name {name!r}")
        if "model" in item:
            model, model_tags = thruster_model(w, f"{ik}.model", item["model"])
        elif default_model is not None:
            model, model_tags = default_model
        else:
            raise w.err(f"{ik}.model", "missing: give 'model' here or for all thrusters")
        pwm = {
            k: number(w, f"{ik}.{k}", item.get(k, m.get(k)))
            for k in ("pwm_min_us", "pwm_max_us")
            if k in item or k in m
        }
        try:
            thruster = ThrusterParams(
                name=name,
                position=vector(w, f"{ik}.position", item["position"], 3),
                direction=vector(w, f"{ik}.direction", item["direction"], 3),
                model=model,
                **pwm,
            )
        except ParameterError as err:
            raise err.with_context(file=w.file, key_prefix=w.prefix + ik) from None
        out.append(thruster)
        provs[f"thrusters.{name}"] = provenance(w, ik, item, group)
        provs[f"thrusters.{name}.model"] = provenance(w, f"{ik}.model", model_tags, group)
    return tuple(out), provs


def ports(w: Where, key: str, x: Any) -> tuple[dict[str, Port], dict[str, Provenance]]:
    """The ``ports:`` group: named docking points with unit outward normals, tagged."""
    if w.override and isinstance(x, dict) and not set(x) <= {"items", *TAG_KEYS}:
        x = {"items": x}
    m = mapping(w, key, x, ("items", *TAG_KEYS), ("items",))
    group = provenance(w, key, m)
    items = m["items"]
    if not isinstance(items, dict) or not items:
        raise w.err(f"{key}.items", "must be a non-empty mapping of port name to {position, normal}")
    ports: dict[str, Port] = {}
    provs: dict[str, Provenance] = {}
    for name, raw in items.items():
        pk = f"{key}.items.{name}"
        item = mapping(w, pk, raw, ("position", "normal", *TAG_KEYS), ("position", "normal"))
        normal = vector(w, f"{pk}.normal", item["normal"], 3)
        length = float(np.linalg.norm(normal))
        if length < 1e-9:
            raise w.err(f"{pk}.normal", "must not be the zero vector")
        name = string(w, pk, name)
        ports[name] = Port(
            name=name, position=vector(w, f"{pk}.position", item["position"], 3), normal=normal / length
        )
        provs[f"ports.{name}"] = provenance(w, pk, item, group)
    return ports, provs


def frozen(arr: np.ndarray) -> np.ndarray:
    """A read-only float copy."""
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr
