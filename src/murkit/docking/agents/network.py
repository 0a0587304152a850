"""The network file of a multi-process docking run: link faults, timeouts, agent faults (issue 8, items 2-3).

``murkit dock SCENARIO.yaml --agents processes --network NETWORK.yaml`` reads this file; without it every link is
perfect and the timeouts take their defaults. Every key is validated strictly (unknown keys and wrong types are
errors, numbers like ``1e-3`` are numbers) and every problem is a :class:`murkit.errors.ScenarioError` naming the
file and the dotted key. Example (all keys optional except ``murkit``)::

    murkit: 1
    seed: 7                    # fault realisations are reproducible from this seed
    message:
      precision: float64       # float64 (exact, the default) | float32
      fields: full             # full: X (N+1, 6) and theta (N+1, 3) | pose: N, E, psi of X and theta only
      encoding: raw            # raw (precision, fields) | compact: decimated, quantised poses (in-process)
      stride: 1                # compact: stages between transmitted knots
      quantum_m: 0.001         # compact: position resolution, m
      quantum_rad: 0.001       # compact: angle resolution, rad
      send_threshold_m: 0.0    # event trigger: send when the prediction moved more than this; 0: every round
      min_interval_s: 0.0      # at most one message per this much simulated time
      max_interval_s: null     # heartbeat: send at least this often
      stale_fresh_s: null      # multiplier steps full up to this data age, damped (fresh/age) beyond; null: off
      stale_max_age_s: null    # freeze the multipliers on data older than this
      update_on: every_round   # every_round | new_data: step the multipliers once per received message
      neighbour_consensus: sent # sent | rebuilt: a neighbour's theta from its pose and the receiver's multipliers
    timing:
      round_period_s: 0.0167   # simulated duration of one negotiation round; default dt / rounds
      link_timeout_s: 0.5      # simulated: a neighbour silent this long is lost -> hold position
      round_timeout_s: 5.0     # wall clock: wait this long for a neighbour's message of a round
      sample_timeout_s: 30.0   # wall clock: an agent that does not report a sample in time is stuck
      startup_timeout_s: 120.0 # wall clock: agents must be up (solvers built, links matched) by then
    hold:
      natural_frequency: 1.0   # rad/s of the position hold used after a lost link
    defaults:                  # every directed link not listed below
      latency_s: 0.0           # one-way delay, s
      jitter_s: 0.0            # delay varies uniformly in [latency - jitter, latency + jitter] (>= 0)
      loss: 0.0                # probability a message is lost
      reorder: 0.0             # probability a message is held back by reorder_delay_s (later ones overtake)
      reorder_delay_s: 0.05
      bandwidth_bps: null      # link capacity, bit/s (messages queue behind each other); null: unlimited
      queue_limit: null        # with a bandwidth cap: at most this many messages on the link, more are dropped
      corrupt: 0.0             # probability a delivered message's payload is corrupted (a number becomes NaN)
    links:
      - {between: [v1, v2], latency_s: 0.1, loss: 0.1}   # both directions
      - {from: v2, to: v1, loss: 0.3}                     # one direction (later entries win)
    agents:
      v2: {crash_at_sample: 20}   # or stuck_at_sample: the agent stops answering (lifecycle tests)

Faults act in simulated time (see :mod:`murkit.docking.agents.link_faults`); the wall-clock timeouts guard against
real failures (a crashed, stuck or slow process). ``round_period_s`` times the number of rounds must fit in
the sample time δt.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, model_validator

from murkit.docking.message_policy import MessageOptions, StalePolicy
from murkit.docking.setup import DockingScenario
from murkit.errors import ScenarioError
from murkit.formats.limits import MAX_DURATION_S
from murkit.formats.schema import StrictModel
from murkit.formats.yaml_io import load_yaml, require_versioned_mapping, scenario_error_from_validation

FORMAT_VERSION = 1
"""The network-file format version this loader reads (the ``murkit:`` key)."""

MAX_WALL_TIMEOUT_S = 3600.0
"""Longest wall-clock timeout, s: a larger one would leave a run hanging for hours on a dead agent."""

NonNeg = Annotated[float, Field(ge=0.0, le=MAX_DURATION_S, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0.0, le=MAX_DURATION_S, allow_inf_nan=False)]
WallTimeout = Annotated[float, Field(gt=0.0, le=MAX_WALL_TIMEOUT_S, allow_inf_nan=False)]
Probability = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]


class LinkFaultsFile(StrictModel):
    """``defaults`` and the fault keys of a ``links`` entry."""

    latency_s: NonNeg | None = None
    jitter_s: NonNeg | None = None
    loss: Probability | None = None
    reorder: Probability | None = None
    reorder_delay_s: NonNeg | None = None
    bandwidth_bps: Positive | None = None
    queue_limit: Annotated[int, Field(ge=1)] | None = None
    corrupt: Probability | None = None


class LinkEntryFile(LinkFaultsFile):
    """``links[i]``: ``between: [a, b]`` (both directions) or ``from`` and ``to`` (one direction)."""

    between: Annotated[list[str], Field(min_length=2, max_length=2)] | None = None
    from_: str | None = Field(default=None, alias="from")
    to: str | None = None

    @model_validator(mode="after")
    def _check(self) -> LinkEntryFile:
        if (self.between is None) == (self.from_ is None and self.to is None):
            raise ValueError("give either 'between: [a, b]' or both 'from' and 'to'")
        if self.between is None and (self.from_ is None or self.to is None):
            raise ValueError("a directed link needs both 'from' and 'to'")
        return self


class TimingFile(StrictModel):
    """``timing``."""

    round_period_s: Positive | None = None
    link_timeout_s: Positive = 0.5
    round_timeout_s: WallTimeout = 5.0
    sample_timeout_s: WallTimeout | None = None
    startup_timeout_s: WallTimeout = 120.0


class MessageFile(StrictModel):
    """``message``: the encoding of the negotiation messages."""

    precision: Literal["float64", "float32"] = "float64"
    fields: Literal["full", "pose"] = "full"
    encoding: Literal["raw", "compact"] = "raw"
    stride: Annotated[int, Field(ge=1, le=255)] = 1
    quantum_m: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)] = 1e-3
    quantum_rad: Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)] = 1e-3
    send_threshold_m: NonNeg = 0.0
    min_interval_s: NonNeg = 0.0
    max_interval_s: Positive | None = None
    stale_fresh_s: NonNeg | None = None
    stale_max_age_s: Positive | None = None
    update_on: Literal["every_round", "new_data"] = "every_round"
    neighbour_consensus: Literal["sent", "rebuilt"] = "sent"

    @model_validator(mode="after")
    def _check(self) -> MessageFile:
        if self.stale_max_age_s is not None and self.stale_fresh_s is None:
            raise ValueError("stale_max_age_s needs stale_fresh_s")
        if (
            self.stale_max_age_s is not None
            and self.stale_fresh_s is not None
            and self.stale_max_age_s < self.stale_fresh_s
        ):
            raise ValueError("stale_max_age_s must be at least stale_fresh_s")
        return self

    def options(self) -> MessageOptions:
        """The domain object."""
        stale = None
        if self.stale_fresh_s is not None:
            stale = StalePolicy(fresh_s=self.stale_fresh_s, max_age_s=self.stale_max_age_s)
        return MessageOptions(
            encoding=self.encoding,
            stride=self.stride,
            quantum_m=self.quantum_m,
            quantum_rad=self.quantum_rad,
            send_threshold_m=self.send_threshold_m,
            min_interval_s=self.min_interval_s,
            max_interval_s=self.max_interval_s,
            stale=stale,
            update_on=self.update_on,
            neighbour_consensus=self.neighbour_consensus,
        )


class HoldFile(StrictModel):
    """``hold``: the position hold after a lost link."""

    natural_frequency: Positive = 1.0


class AgentFaultsFile(StrictModel):
    """``agents.<vehicle>``: process faults injected for lifecycle tests."""

    crash_at_sample: Annotated[int, Field(ge=0)] | None = None
    stuck_at_sample: Annotated[int, Field(ge=0)] | None = None


class NetworkFile(StrictModel):
    """The whole network file."""

    murkit: Literal[1]
    description: str | None = None
    seed: Annotated[int, Field(ge=0)] = 0
    message: MessageFile = Field(default_factory=MessageFile)
    timing: TimingFile = Field(default_factory=TimingFile)
    hold: HoldFile = Field(default_factory=HoldFile)
    defaults: LinkFaultsFile = Field(default_factory=LinkFaultsFile)
    links: list[LinkEntryFile] = Field(default_factory=list)
    agents: dict[str, AgentFaultsFile] = Field(default_factory=dict)


# -- domain objects -----------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True, slots=True)
class LinkFaults:
    """Faults of one directed link (see :mod:`murkit.docking.agents.link_faults` for the model).

    Parameters
    ----------
    latency_s : float
        One-way delay, s (simulated time).
    jitter_s : float
        Half-width of the uniform delay variation, s; the delay never goes below zero.
    loss : float
        Probability that a message is lost, in [0, 1].
    reorder : float
        Probability that a message is held back by ``reorder_delay_s`` (so later messages overtake it).
    reorder_delay_s : float
        Extra delay of a held-back message, s.
    bandwidth_bps : float or None
        Capacity of the link, bit/s; messages are transmitted one after another. None: unlimited.
    queue_limit : int or None
        With a bandwidth cap, the most messages in transmission or waiting on the link; a message that finds
        the link full is dropped. None: unlimited.
    corrupt : float
        Probability that a message that is not lost arrives with a corrupted payload (one number NaN, as from
        a bit error in a float's exponent): the receiver must refuse it and carry on as if it were lost.
    """

    latency_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0
    reorder: float = 0.0
    reorder_delay_s: float = 0.05
    bandwidth_bps: float | None = None
    queue_limit: int | None = None
    corrupt: float = 0.0

    def __post_init__(self) -> None:
        for name in ("latency_s", "jitter_s", "reorder_delay_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a non-negative finite number")
        for name in ("loss", "reorder", "corrupt"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1]")
        if self.bandwidth_bps is not None and not (
            math.isfinite(self.bandwidth_bps) and self.bandwidth_bps > 0
        ):
            raise ValueError("bandwidth_bps must be positive")
        if self.queue_limit is not None and self.queue_limit < 1:
            raise ValueError("queue_limit must be at least 1")

    @property
    def perfect(self) -> bool:
        """No fault at all: every message arrives at once."""
        return (
            self.latency_s == 0.0
            and self.jitter_s == 0.0
            and self.loss == 0.0
            and self.reorder == 0.0
            and self.bandwidth_bps is None
            and self.corrupt == 0.0
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping (for ``summary.json``)."""
        return {
            "latency_s": self.latency_s,
            "jitter_s": self.jitter_s,
            "loss": self.loss,
            "reorder": self.reorder,
            "reorder_delay_s": self.reorder_delay_s,
            "bandwidth_bps": self.bandwidth_bps,
            "queue_limit": self.queue_limit,
            "corrupt": self.corrupt,
        }


@dataclass(frozen=True, kw_only=True, slots=True)
class Timing:
    """Round timing and timeouts of a multi-process run.

    Parameters
    ----------
    round_period_s : float
        Simulated duration of one negotiation round, s (``rounds · round_period_s ≤ δt``).
    link_timeout_s : float
        Simulated time without a message from a neighbour after which the link counts as lost, s.
    round_timeout_s : float
        Wall-clock time an agent waits for a neighbour's message of the current round, s.
    sample_timeout_s : float
        Wall-clock time the coordinator waits for an agent's report of a sample before declaring it stuck, s.
    startup_timeout_s : float
        Wall-clock time allowed for all agents to come up, s.
    """

    round_period_s: float
    link_timeout_s: float = 0.5
    round_timeout_s: float = 5.0
    sample_timeout_s: float = 30.0
    startup_timeout_s: float = 120.0


@dataclass(frozen=True, kw_only=True, slots=True)
class AgentFaults:
    """Process faults injected into one agent (lifecycle tests): crash or hang at a sample."""

    crash_at_sample: int | None = None
    stuck_at_sample: int | None = None


@dataclass(frozen=True, kw_only=True, slots=True)
class NetworkSpec:
    """Everything a multi-process docking run needs beyond the scenario.

    Parameters
    ----------
    seed : int
        Seed of the fault realisations.
    precision : {"float64", "float32"}
        Number format of the negotiation messages.
    fields : {"full", "pose"}
        Transmit the whole predicted state or only the pose columns (N, E, ψ) the neighbours use.
    timing : Timing
    hold_natural_frequency : float
        Natural frequency of the position hold after a lost link, rad/s.
    links : mapping (sender, recipient) -> LinkFaults
        Every directed link of the communication graph.
    agents : mapping vehicle -> AgentFaults
    source : str, optional
        File the spec came from.
    message : MessageOptions
        Encoding, event trigger and stale-data policy of the in-process link model
        (:mod:`murkit.docking.link_transport`); the defaults are today's messages.
    """

    seed: int
    precision: str
    fields: str
    timing: Timing
    hold_natural_frequency: float
    links: Mapping[tuple[str, str], LinkFaults]
    agents: Mapping[str, AgentFaults] = field(default_factory=dict)
    source: str | None = None
    message: MessageOptions = field(default_factory=MessageOptions)

    @property
    def faulty(self) -> bool:
        """Any link fault configured."""
        return any(not f.perfect for f in self.links.values())

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping (for ``summary.json``)."""
        return {
            "source": self.source,
            "seed": self.seed,
            "message": {"precision": self.precision, "fields": self.fields, **_options_dict(self.message)},
            "timing": {
                "round_period_s": self.timing.round_period_s,
                "link_timeout_s": self.timing.link_timeout_s,
                "round_timeout_s": self.timing.round_timeout_s,
                "sample_timeout_s": self.timing.sample_timeout_s,
                "startup_timeout_s": self.timing.startup_timeout_s,
            },
            "hold_natural_frequency": self.hold_natural_frequency,
            "links": {f"{a}->{b}": f.as_dict() for (a, b), f in self.links.items()},
            "agents": {
                k: {"crash_at_sample": v.crash_at_sample, "stuck_at_sample": v.stuck_at_sample}
                for k, v in self.agents.items()
            },
        }


def _options_dict(opt: MessageOptions) -> dict[str, Any]:
    return {
        "encoding": opt.encoding,
        "stride": opt.stride,
        "quantum_m": opt.quantum_m,
        "quantum_rad": opt.quantum_rad,
        "send_threshold_m": opt.send_threshold_m,
        "min_interval_s": opt.min_interval_s,
        "max_interval_s": opt.max_interval_s,
        "stale_fresh_s": None if opt.stale is None else opt.stale.fresh_s,
        "stale_max_age_s": None if opt.stale is None else opt.stale.max_age_s,
        "update_on": opt.update_on,
        "neighbour_consensus": opt.neighbour_consensus,
    }


def directed_links(scenario: DockingScenario) -> list[tuple[str, str]]:
    """Both directions of every communication link, in link order."""
    out: list[tuple[str, str]] = []
    for a, b in scenario.links:
        out += [(a, b), (b, a)]
    return out


def _merge(base: LinkFaults, over: LinkFaultsFile) -> LinkFaults:
    values = base.as_dict()
    for name in values:
        v = getattr(over, name)
        if v is not None:
            values[name] = v
    return LinkFaults(**values)


def network_from_dict(data: Any, scenario: DockingScenario, *, file: str | None = None) -> NetworkSpec:
    """Validate a parsed network file against the scenario it runs with.

    Parameters
    ----------
    data : mapping
        The parsed file.
    scenario : DockingScenario
        Vehicles and links the file refers to; its δt and rounds bound ``timing.round_period_s``.
    file : str, optional
        File name for the messages.

    Raises
    ------
    ScenarioError
        Any problem, naming the file and the dotted key.
    """
    data = require_versioned_mapping(data, file=file, version=FORMAT_VERSION, document="a network file")
    try:
        doc = NetworkFile.model_validate(data)
    except ValidationError as err:
        raise scenario_error_from_validation(
            err, file=file, data=data, model=NetworkFile, document="network file"
        ) from None
    vehicles = set(scenario.vehicle_names())
    directed = directed_links(scenario)
    dt, rounds = scenario.controller.dt, scenario.controller.rounds

    period = doc.timing.round_period_s if doc.timing.round_period_s is not None else dt / rounds
    if period * rounds > dt * (1.0 + 1e-9):
        raise ScenarioError(
            f"{rounds} rounds of {period} s do not fit in the sample time dt = {dt} s",
            file=file,
            key="timing.round_period_s",
        )
    sample_timeout = doc.timing.sample_timeout_s
    if sample_timeout is None:
        sample_timeout = rounds * doc.timing.round_timeout_s + 30.0
    timing = Timing(
        round_period_s=period,
        link_timeout_s=doc.timing.link_timeout_s,
        round_timeout_s=doc.timing.round_timeout_s,
        sample_timeout_s=sample_timeout,
        startup_timeout_s=doc.timing.startup_timeout_s,
    )

    default = _merge(LinkFaults(), doc.defaults)
    links: dict[tuple[str, str], LinkFaults] = dict.fromkeys(directed, default)
    for i, entry in enumerate(doc.links):
        if entry.between is not None:
            ends = [
                (entry.between[0], f"links[{i}].between[0]"),
                (entry.between[1], f"links[{i}].between[1]"),
            ]
        else:
            ends = [(entry.from_ or "", f"links[{i}].from"), (entry.to or "", f"links[{i}].to")]
        for name, key in ends:
            if name not in vehicles:
                raise ScenarioError(f"unknown vehicle {name!r}", file=file, key=key)
        a, b = ends[0][0], ends[1][0]
        if (a, b) not in links:
            raise ScenarioError(
                f"{a} and {b} are not linked in the scenario (its 'links')",
                file=file,
                key=f"links[{i}]",
            )
        pairs = [(a, b), (b, a)] if entry.between is not None else [(a, b)]
        for pair in pairs:
            links[pair] = _merge(links[pair], entry)
    agents: dict[str, AgentFaults] = {}
    for name, faults in doc.agents.items():
        if name not in vehicles:
            raise ScenarioError(f"unknown vehicle {name!r}", file=file, key=f"agents.{name}")
        agents[name] = AgentFaults(
            crash_at_sample=faults.crash_at_sample, stuck_at_sample=faults.stuck_at_sample
        )
    return NetworkSpec(
        seed=doc.seed,
        precision=doc.message.precision,
        fields=doc.message.fields,
        timing=timing,
        hold_natural_frequency=doc.hold.natural_frequency,
        links=links,
        agents=agents,
        source=file,
        message=doc.message.options(),
    )


def default_network(scenario: DockingScenario) -> NetworkSpec:
    """The network of a run without a network file: perfect links, default timeouts, float64 messages."""
    return network_from_dict({"murkit": FORMAT_VERSION}, scenario)


def load_network(path: str | os.PathLike[str], scenario: DockingScenario) -> NetworkSpec:
    """Read and validate a network file (see the module docstring for its keys).

    Parameters
    ----------
    path : YAML file
    scenario : DockingScenario
        The scenario the run uses.

    Returns
    -------
    NetworkSpec
    """
    name = str(path)
    return network_from_dict(load_yaml(Path(path)), scenario, file=name)
