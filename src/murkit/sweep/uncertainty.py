"""The ``uncertainties:`` section of a scenario file: strict schema, seeds and reproducible draws (spec 00, sweeps).

Format (every unknown key is an error; every error names the file and the dotted key)::

    uncertainties:
      seed: 2024                     # base seed (int >= 0), required
      parameters:                    # at least one
        - key: linear_damping[0]     # what varies (below)
          modules: [B]               # which modules (at least one)
          distribution: uniform      # normal (mean, std) or uniform (low, high)
          low: -5.0
          high: 5.0
          relative: false            # false: value = nominal + X; true: value = nominal * (1 + X)
          shared: false              # true: one draw X for all listed modules; false: one per module
        - {key: mass, modules: [A, B], distribution: normal, std: 0.05, relative: true}
      bands: [A.x, A.y, A.yaw]       # trajectory signals for percentile bands (optional)
      metrics: [final.A.yaw, max.A.u] # end metrics <stat>.<signal>, stat in final|min|max|mean|absmax (optional)

``X`` is drawn from the distribution (``mean`` defaults to 0); with ``relative: true`` it is a fraction of the
nominal value. Keys (indices count from 0):

- preset keys, applied as preset overrides: ``mass`` (kg), ``volume`` (m^3; the preset must give
  ``buoyancy: {volume: ...}``), ``inertia[i]`` (diagonal entry about the CoM, kg m^2), ``added_mass[i]``,
  ``linear_damping[i]``, ``quadratic_damping[i]`` (positive magnitudes, i = 0..5 surge..yaw), ``r_b[i]`` (m, in
  the preset file's body frame, as overrides are);
- initial conditions: ``initial.position[i]`` (m, {n}), ``initial.euler_deg[i]`` (deg), ``initial.velocity[i]``
  (m/s, rad/s, {b}); position and attitude only for modules not connected at t = 0 (moving one end of a weld
  would break it; vary the velocity instead, which the simulator projects onto the connections);
- inputs: ``input.wrench[i]`` (N, N m, {b}) and ``input.pwm[i]`` (us, constant PWM commands only, absolute).

Every other parameter keeps its nominal value as the simulator uses it (varying ``mass`` does not move the
inertia about the CoM). Seeds: sample ``k`` draws from ``numpy.random.default_rng(SeedSequence(seed,
spawn_key=(k,)))``, the same stream as ``SeedSequence(seed).spawn(N)[k]`` for any ``N > k``, so a sample's draws
depend only on the seed and ``k``; within a sample, the parameters draw in file order and, per parameter, the
modules in the listed order.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, ValidationError

from murkit.backend import NUMPY
from murkit.errors import ScenarioError
from murkit.formats.limits import MAX_PARAMETER
from murkit.formats.schema import StrictModel
from murkit.formats.schema_errors import scenario_error_from_validation
from murkit.kinematics.rotations import euler_from_quat
from murkit.results import MODULE_FIELDS
from murkit.scenario.morphology import MorphologyScenario

SECTION = "uncertainties"
"""Name of the scenario section this module validates."""

DISTRIBUTIONS: tuple[str, ...] = ("normal", "uniform")
PRESET_KEYS: dict[str, int] = {
    "mass": 0,
    "volume": 0,
    "inertia": 3,
    "added_mass": 6,
    "linear_damping": 6,
    "quadratic_damping": 6,
    "r_b": 3,
}
"""Uncertain preset keys and their length (0: a scalar, written without an index)."""
INITIAL_KEYS: dict[str, int] = {"position": 3, "euler_deg": 3, "velocity": 6}
"""Uncertain initial-condition keys (``initial.<key>[i]``) and their length."""
INPUT_KEYS: dict[str, int] = {"wrench": 6, "pwm": -1}
"""Uncertain input keys (``input.<key>[i]``) and their length (-1: the module's thruster count)."""
METRIC_STATS: tuple[str, ...] = ("final", "min", "max", "mean", "absmax")
"""End-metric statistics of a signal over the run (``mean`` is the time average, trapezoidal)."""

_KEY_TABLES: dict[str, dict[str, int]] = {"preset": PRESET_KEYS, "initial": INITIAL_KEYS, "input": INPUT_KEYS}
"""The uncertain keys of each group and their lengths."""
_KEY_RE = re.compile(r"^(?:(?P<group>initial|input)\.)?(?P<field>[a-z_]+)(?:\[(?P<index>\d+)\])?$")


_Value = Annotated[float, Field(ge=-MAX_PARAMETER, le=MAX_PARAMETER)]
"""A distribution's mean or bound (SI, or a fraction when relative), within the plausibility bound of presets."""


class ParameterSpec(StrictModel):
    """One entry of ``uncertainties.parameters`` (see the module docstring)."""

    key: Annotated[str, Field(min_length=1)]
    modules: Annotated[list[str], Field(min_length=1)]
    distribution: Literal["normal", "uniform"]
    relative: bool
    shared: bool = False
    mean: _Value | None = None
    std: Annotated[float, Field(gt=0, le=MAX_PARAMETER)] | None = None
    low: _Value | None = None
    high: _Value | None = None


class UncertaintiesSpec(StrictModel):
    """The ``uncertainties:`` section (see the module docstring)."""

    seed: Annotated[int, Field(ge=0, lt=2**128)]
    parameters: Annotated[list[ParameterSpec], Field(min_length=1)]
    bands: list[str] | None = None
    metrics: list[str] | None = None


@dataclass(frozen=True, kw_only=True, slots=True)
class UncertainParameter:
    """One validated uncertain parameter.

    Attributes
    ----------
    key : str
        As written, e.g. ``"linear_damping[0]"`` or ``"initial.velocity[2]"``.
    group : ``"preset"``, ``"initial"`` or ``"input"``
    field : str
        The key without group and index (``"linear_damping"``).
    index : int or None
        Entry of a vector key; None for ``mass`` and ``volume``.
    modules : tuple of str
        Modules it applies to, in the listed (drawing) order.
    nominal : tuple of float
        Nominal value per module (same order), in the key's unit.
    distribution : ``"normal"`` or ``"uniform"``
    relative : bool
        ``value = nominal * (1 + X)`` when true, ``nominal + X`` when false.
    shared : bool
        One draw for all modules (true) or one per module (false).
    mean, std : float
        Normal distribution of X (std 0 for a uniform one).
    low, high : float
        Uniform distribution of X (both 0 for a normal one).
    """

    key: str
    group: str
    field: str
    index: int | None
    modules: tuple[str, ...]
    nominal: tuple[float, ...]
    distribution: str
    relative: bool
    shared: bool
    mean: float = 0.0
    std: float = 0.0
    low: float = 0.0
    high: float = 0.0

    def labels(self) -> tuple[str, ...]:
        """Names of the drawn values, ``<module>.<key>`` per module (e.g. ``"B.linear_damping[0]"``)."""
        return tuple(f"{m}.{self.key}" for m in self.modules)

    def value(self, nominal: float, x: float) -> float:
        """The parameter value for a draw ``x`` of X (see :attr:`relative`)."""
        return nominal * (1.0 + x) if self.relative else nominal + x


@dataclass(frozen=True, kw_only=True, slots=True)
class Metric:
    """An end metric: a statistic of one trajectory signal over the run.

    Attributes
    ----------
    stat : one of :data:`METRIC_STATS`
    signal : str
        A trajectory column (``<module>.<field>``).
    """

    stat: str
    signal: str

    @property
    def name(self) -> str:
        """Column name in ``metrics.csv`` (``<stat>.<signal>``)."""
        return f"{self.stat}.{self.signal}"

    def evaluate(self, t: np.ndarray, y: np.ndarray) -> float:
        """The statistic of samples ``y`` (k,) at times ``t`` (k,), s; NaN when there is no finite sample."""
        ok = np.isfinite(y)
        if not np.any(ok):
            return float("nan")
        t, y = t[ok], y[ok]
        if self.stat == "final":
            return float(y[-1])
        if self.stat == "min":
            return float(np.min(y))
        if self.stat == "max":
            return float(np.max(y))
        if self.stat == "absmax":
            return float(np.max(np.abs(y)))
        if y.size == 1 or t[-1] <= t[0]:
            return float(y[0])
        return float(np.trapezoid(y, t) / (t[-1] - t[0]))


@dataclass(frozen=True, kw_only=True, slots=True)
class SweepSpec:
    """A validated ``uncertainties:`` section.

    Attributes
    ----------
    seed : int
        Base seed.
    parameters : tuple of UncertainParameter
    bands : tuple of str
        Trajectory signals whose percentile bands are aggregated (and stored per sample).
    metrics : tuple of Metric
        End metrics computed per sample.
    """

    seed: int
    parameters: tuple[UncertainParameter, ...]
    bands: tuple[str, ...]
    metrics: tuple[Metric, ...]

    def labels(self) -> tuple[str, ...]:
        """Names of every drawn value, in drawing order."""
        return tuple(label for p in self.parameters for label in p.labels())

    def signals(self) -> tuple[str, ...]:
        """Trajectory signals each sample keeps: the band signals, then those only metrics use."""
        out = list(self.bands)
        out.extend(m.signal for m in self.metrics if m.signal not in out)
        return tuple(dict.fromkeys(out))


def sample_seed(seed: int, k: int) -> np.random.SeedSequence:
    """The seed sequence of sample ``k``: ``SeedSequence(seed, spawn_key=(k,))`` (= ``spawn(N)[k]``)."""
    return np.random.SeedSequence(seed, spawn_key=(k,))


def draw_values(spec: SweepSpec, k: int) -> dict[str, float]:
    """Draw the uncertain values of sample ``k``.

    Parameters
    ----------
    spec : SweepSpec
    k : int
        Sample index (>= 0).

    Returns
    -------
    dict of label to value
        Per :meth:`SweepSpec.labels`, the value (in the key's unit) that sample ``k`` simulates.
    """
    rng = np.random.default_rng(sample_seed(spec.seed, k))
    out: dict[str, float] = {}
    for p in spec.parameters:
        n = 1 if p.shared else len(p.modules)
        if p.distribution == "normal":
            x = rng.normal(p.mean, p.std, size=n)
        else:
            x = rng.uniform(p.low, p.high, size=n)
        for j, (label, nominal) in enumerate(zip(p.labels(), p.nominal, strict=True)):
            out[label] = p.value(nominal, float(x[0 if p.shared else j]))
    return out


# --- validation -------------------------------------------------------------------------------------------------


def _err(message: str, file: str | None, key: str) -> ScenarioError:
    return ScenarioError(message, file=file, key=key)


def signal_names(scenario: MorphologyScenario) -> tuple[str, ...]:
    """Every trajectory column of a scenario's run but ``t`` (``<module>.<field>``, ``pwm<k>``, ``thrust<k>``)."""
    names: list[str] = []
    for m in scenario.morphology.modules:
        names.extend(f"{m.name}.{f}" for f in MODULE_FIELDS)
    for m in scenario.morphology.modules:
        names.extend(f"{m.name}.pwm{j + 1}" for j in range(len(m.thrusters)))
        names.extend(f"{m.name}.thrust{j + 1}" for j in range(len(m.thrusters)))
    return tuple(names)


def _connected_at_start(scenario: MorphologyScenario) -> set[str]:
    return {end for c in scenario.morphology.connections for end in (c.a, c.b)}


def _nominal(
    scenario: MorphologyScenario,
    raw: Mapping[str, Any],
    group: str,
    field: str,
    index: int | None,
    module: str,
    file: str | None,
    key: str,
) -> float:
    """The nominal value of one uncertain entry of one module (see the module docstring for units)."""
    if group == "preset":
        preset = scenario.presets[module]
        params = preset.params
        if field == "mass":
            return float(params.mass)
        if field == "volume":
            if params.volume is None:
                raise _err(
                    f"module '{module}' is neutrally buoyant (buoyancy: neutral) and has no volume to vary; "
                    "give its preset 'buoyancy: {volume: ...}' in overrides, or vary 'mass'",
                    file,
                    key,
                )
            return float(params.volume)
        assert index is not None
        if field == "inertia":
            return float(params.inertia[index, index])
        if field == "r_b":
            return float((params.r_b + preset.r_g)[index])
        return float(getattr(params, field)[index])
    assert index is not None
    if group == "initial":
        spec = raw["modules"][module]
        if field == "euler_deg":
            if spec.get("euler_deg") is not None:
                return float(spec["euler_deg"][index])
            q = np.asarray(spec.get("quaternion") or [1.0, 0.0, 0.0, 0.0], dtype=float)
            return float(np.degrees(np.asarray(euler_from_quat(NUMPY, q / np.linalg.norm(q))))[index])
        default = [0.0] * INITIAL_KEYS[field]
        return float((spec.get(field) or default)[index])
    inputs = (raw.get("inputs") or {}).get(module) or {}
    if field == "wrench":
        return float((inputs.get("wrench") or [0.0] * 6)[index])
    pwm = inputs.get("pwm")
    if not isinstance(pwm, list):
        what = "a PWM table" if isinstance(pwm, dict) else "no PWM input"
        raise _err(
            f"module '{module}' has {what}; 'input.pwm' varies constant PWM commands (inputs.{module}.pwm: "
            "[..])",
            file,
            key,
        )
    return float(pwm[index])


def _parse_key(where: str, spec: ParameterSpec, file: str | None) -> tuple[str, str, int | None]:
    """``(group, field, index)`` of an uncertain key such as ``linear_damping[0]`` or ``initial.velocity[2]``."""
    match = _KEY_RE.match(spec.key)
    allowed = f"{', '.join(PRESET_KEYS)}, initial.{{{', '.join(INITIAL_KEYS)}}}[i], input.{{{', '.join(INPUT_KEYS)}}}[i]"
    if match is None:
        raise _err(f"cannot read key '{spec.key}' (allowed: {allowed})", file, f"{where}.key")
    group = match["group"] or "preset"
    if match["field"] not in _KEY_TABLES[group]:
        raise _err(f"unknown uncertain key '{spec.key}' (allowed: {allowed})", file, f"{where}.key")
    return group, match["field"], None if match["index"] is None else int(match["index"])


def _check_modules(
    where: str,
    spec: ParameterSpec,
    key: tuple[str, str, int | None],
    scenario: MorphologyScenario,
    file: str | None,
) -> None:
    """The listed modules exist, once each, and the index fits the key's length for each of them."""
    group, field, index = key
    names = scenario.morphology.names
    for i, m in enumerate(spec.modules):
        if m not in names:
            raise _err(f"unknown module '{m}' (modules: {', '.join(names)})", file, f"{where}.modules[{i}]")
        if m in spec.modules[:i]:
            raise _err(f"module '{m}' is listed twice", file, f"{where}.modules[{i}]")
    length = _KEY_TABLES[group][field]
    for m in spec.modules:
        n = len(scenario.morphology.modules[scenario.morphology.index(m)].thrusters) if length < 0 else length
        if length < 0 and n == 0:
            raise _err(f"module '{m}' has no thrusters, so no PWM commands to vary", file, f"{where}.key")
        if n == 0 and index is not None:
            raise _err(f"'{field}' is a scalar: write it without an index", file, f"{where}.key")
        if n > 0 and index is None:
            raise _err(
                f"'{field}' has {n} entries: give one as '{field}[i]', i = 0..{n - 1}", file, f"{where}.key"
            )
        if index is not None and index >= n:
            raise _err(
                f"index {index} is out of range for '{field}' of module '{m}' ({n} entries, i = 0..{n - 1})",
                file,
                f"{where}.key",
            )


def _check_variable(
    where: str,
    spec: ParameterSpec,
    key: tuple[str, str, int | None],
    scenario: MorphologyScenario,
    file: str | None,
) -> None:
    """Initial poses vary only for modules free at t = 0; PWM uncertainty is absolute."""
    group, field, _ = key
    if group == "initial" and field in ("position", "euler_deg"):
        connected = _connected_at_start(scenario)
        for i, m in enumerate(spec.modules):
            if m in connected:
                raise _err(
                    f"module '{m}' is connected at t = 0: varying its initial {field} would break the "
                    "connection; vary 'initial.velocity[i]' instead (velocities are projected onto the "
                    "connections)",
                    file,
                    f"{where}.modules[{i}]",
                )
    if group == "input" and field == "pwm" and spec.relative:
        raise _err("PWM uncertainty must be absolute (us): set 'relative: false'", file, f"{where}.relative")


def _check_distribution(where: str, spec: ParameterSpec, file: str | None) -> None:
    """A normal distribution takes mean and std (> 0); a uniform one low < high; neither the other's keys."""
    if spec.distribution == "normal":
        for name in ("low", "high"):
            if getattr(spec, name) is not None:
                raise _err(f"'{name}' is for a uniform distribution; a normal one takes mean and std", file,
                           f"{where}.{name}")  # fmt: skip
        if spec.std is None:
            raise _err("a normal distribution needs 'std' (> 0)", file, f"{where}.std")
        return
    for name in ("mean", "std"):
        if getattr(spec, name) is not None:
            raise _err(f"'{name}' is for a normal distribution; a uniform one takes low and high", file,
                       f"{where}.{name}")  # fmt: skip
    for name in ("low", "high"):
        if getattr(spec, name) is None:
            raise _err(f"a uniform distribution needs '{name}'", file, f"{where}.{name}")
    assert spec.low is not None and spec.high is not None
    if not spec.low < spec.high:
        raise _err(f"'low' ({spec.low}) must be less than 'high' ({spec.high})", file, f"{where}.high")


def _parameter(
    j: int,
    spec: ParameterSpec,
    scenario: MorphologyScenario,
    raw: Mapping[str, Any],
    file: str | None,
) -> UncertainParameter:
    where = f"{SECTION}.parameters[{j}]"
    key = _parse_key(where, spec, file)
    _check_modules(where, spec, key, scenario, file)
    _check_variable(where, spec, key, scenario, file)
    _check_distribution(where, spec, file)
    group, field, index = key
    nominal = tuple(
        _nominal(scenario, raw, group, field, index, m, file, f"{where}.key") for m in spec.modules
    )
    if spec.relative:
        for i, (m, v) in enumerate(zip(spec.modules, nominal, strict=True)):
            if v == 0.0:
                raise _err(
                    f"the nominal '{spec.key}' of module '{m}' is 0, so a relative uncertainty would not vary "
                    "it; set 'relative: false' (an absolute spread in the key's unit)",
                    file,
                    f"{where}.relative" if len(spec.modules) == 1 else f"{where}.modules[{i}]",
                )
    return UncertainParameter(
        key=spec.key,
        group=group,
        field=field,
        index=index,
        modules=tuple(spec.modules),
        nominal=nominal,
        distribution=spec.distribution,
        relative=spec.relative,
        shared=spec.shared,
        mean=spec.mean or 0.0,
        std=spec.std or 0.0,
        low=spec.low or 0.0,
        high=spec.high or 0.0,
    )


def _signals(values: Sequence[str], known: Sequence[str], file: str | None, key: str) -> tuple[str, ...]:
    for i, s in enumerate(values):
        if s not in known:
            hint = ", ".join(known[:8]) + (", ..." if len(known) > 8 else "")
            raise _err(f"unknown trajectory signal '{s}' (signals: {hint})", file, f"{key}[{i}]")
        if s in values[:i]:
            raise _err(f"signal '{s}' is listed twice", file, f"{key}[{i}]")
    return tuple(values)


def _metrics(values: Sequence[str], known: Sequence[str], file: str | None) -> tuple[Metric, ...]:
    key = f"{SECTION}.metrics"
    out: list[Metric] = []
    for i, text in enumerate(values):
        stat, _, signal = text.partition(".")
        if stat not in METRIC_STATS or not signal:
            raise _err(
                f"cannot read metric '{text}': write <stat>.<signal> with stat one of {', '.join(METRIC_STATS)} "
                "(e.g. final.A.yaw)",
                file,
                f"{key}[{i}]",
            )
        if signal not in known:
            raise _err(f"unknown trajectory signal '{signal}' in metric '{text}'", file, f"{key}[{i}]")
        if text in values[:i]:
            raise _err(f"metric '{text}' is listed twice", file, f"{key}[{i}]")
        out.append(Metric(stat=stat, signal=signal))
    return tuple(out)


def parse_uncertainties(scenario: MorphologyScenario, raw: Mapping[str, Any]) -> SweepSpec:
    """Validate a scenario's ``uncertainties:`` section strictly.

    Parameters
    ----------
    scenario : MorphologyScenario
        The nominal scenario (loaded from ``raw``); its presets give the nominal parameter values.
    raw : mapping
        The parsed scenario document (initial conditions and inputs are read from it as written).

    Returns
    -------
    SweepSpec

    Raises
    ------
    ScenarioError
        Naming the scenario file and the dotted key (``uncertainties.parameters[1].std``, ...).
    """
    file = scenario.file
    section = scenario.extras.get(SECTION)
    if section is None:
        raise _err(
            "the scenario declares no uncertainties; add an 'uncertainties:' section with 'seed' and "
            "'parameters' to sweep it",
            file,
            SECTION,
        )
    if not isinstance(section, dict):
        raise _err(
            "must be a mapping with 'seed' and 'parameters' (and optional bands, metrics)", file, SECTION
        )
    try:
        spec = UncertaintiesSpec.model_validate(section)
    except ValidationError as err:
        raise scenario_error_from_validation(err, file=file).with_context(key_prefix=SECTION) from None
    parameters = tuple(_parameter(j, p, scenario, raw, file) for j, p in enumerate(spec.parameters))
    seen: dict[str, int] = {}
    for j, p in enumerate(parameters):
        for label in p.labels():
            if label in seen:
                raise _err(
                    f"'{label}' is already uncertain in parameters[{seen[label]}]",
                    file,
                    f"{SECTION}.parameters[{j}].key",
                )
            seen[label] = j
    known = signal_names(scenario)
    if spec.bands is None:
        bands = tuple(
            f"{m}.{f}" for m in scenario.morphology.names for f in ("x", "y", "z", "roll", "pitch", "yaw")
        )
    else:
        bands = _signals(spec.bands, known, file, f"{SECTION}.bands")
    if spec.metrics is None:
        metrics = tuple(Metric(stat="final", signal=s) for s in bands)
    else:
        metrics = _metrics(spec.metrics, known, file)
    return SweepSpec(seed=spec.seed, parameters=parameters, bands=bands, metrics=metrics)
