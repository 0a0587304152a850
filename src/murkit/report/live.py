"""Watching a run while it runs: ``--live`` serves it over the Foxglove WebSocket protocol (``foxglove-sdk``).

The messages are those of the ROS 2 MCAP file (:mod:`murkit.report.ros2_export`, whose per-sample functions
build them): ``ros2msg`` schemas, CDR payloads, the same frames and topics, stamps ``start + t``:

- ``/tf`` per sample (``world_ned -> <m>/base_link_frd``), ``/<m>/odom`` (ENU/FLU) and ``/<m>/odom_ned``;
- ``/tf_static`` and ``/scene`` (hulls, camera cones, the welds that exist), sent again every
  :data:`REPEAT_PERIOD_S` of wall time so a viewer that connects late still gets them (ROS 2 would latch them);
- ``/events`` (connect, disconnect, docked) when they happen, and ``/scene`` updates for the welds they make or
  break.

Pacing: the run's samples are queued as the simulator records them (:data:`murkit.sim.recorder.SampleObserver`,
or a docking run's samples) and :meth:`LiveServer.pace`, called between the run's chunks (outside the blocks a
signal may not cut, so Ctrl-C acts at once), sends each one when the wall clock reaches its time divided by the
speed factor, sleeping in between: the run is held back to that pace and never gets more than one chunk ahead.
A run slower than the pace is shown as fast as it goes. At most :data:`MAX_RATE_HZ` samples per second of wall
time are sent (the others are skipped; the files keep them all).

Security (decision 012): the server binds to loopback (``127.0.0.1``) unless ``--live-host`` names another
address. The protocol has no authentication and no encryption; the server advertises no capability (no client
publishing, services, parameters or assets), so a client can only watch. Anyone who can reach a non-loopback
port can watch the run: prefer an SSH tunnel (``ssh -L 8765:127.0.0.1:8765 host``).

``foxglove-sdk`` is an optional dependency (``pip install 'murkit[live]'``), imported when the server starts.
"""

from __future__ import annotations

import heapq
import ipaddress
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np

from murkit.errors import MurkitInputError
from murkit.report import ros2_export as ros2
from murkit.report import ros2_schemas as msgs
from murkit.report.result_data import Camera, Event

if TYPE_CHECKING:
    from murkit.docking.setup import DockingScenario
    from murkit.multibody.morphology import Morphology
    from murkit.sim.recorder import SampleObserver
    from murkit.sim.simulation import Simulation

DEFAULT_HOST: str = "127.0.0.1"
"""Address the server binds to unless told otherwise: loopback only."""

DEFAULT_PORT: int = 8765
"""Foxglove's usual WebSocket port."""

INSTALL_HINT: str = "pip install 'murkit[live]'"
"""How to get the optional ``foxglove-sdk``."""

REPEAT_PERIOD_S: float = 1.0
"""Wall seconds between two sends of ``/tf_static`` and the whole ``/scene``."""

MAX_RATE_HZ: float = 50.0
"""Most samples sent per second of wall time: a 3-D view needs no more, and mcap_ros2's pure-Python CDR
encoder costs about 0.2-0.7 ms per message (7 messages per sample for three modules; measured on the
project's busy 2-core machine)."""

RATE_SLACK_S: float = 1e-9
"""Sample times closer than this to the rate's spacing count as on it (times are sums of float steps), s."""

MAX_SPEED: float = 1000.0
"""Largest speed factor accepted (beyond it the pace no longer holds anything back)."""

State = np.ndarray
"""One module's state at one sample, (13,): ``[p_nb_n (3) m, q_nb (4) scalar first, nu (6) m/s, rad/s]``."""


@dataclass(frozen=True, kw_only=True, slots=True)
class LiveOptions:
    """Where and how fast to serve a run.

    Parameters
    ----------
    host : str
        Address to bind (default loopback; see the module docstring on security).
    port : int
        TCP port, 0 for one the system picks (printed when the server starts).
    speed : float
        Pace, simulated seconds per wall second (1 = real time).
    start_ns : int or None
        Stamp of ``t = 0``, ns since the Unix epoch (default: when the server starts).
    """

    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    speed: float = 1.0
    start_ns: int | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.port, int) and 0 <= self.port <= 65535):
            raise MurkitInputError(f"a TCP port is 0 to 65535, got {self.port!r}", key="--live-port")
        if not (math.isfinite(self.speed) and 0.0 < self.speed <= MAX_SPEED):
            raise MurkitInputError(
                f"the live speed is a factor of real time in (0, {MAX_SPEED:g}], got {self.speed!r}",
                key="--live-speed",
            )
        if not self.host.strip():
            raise MurkitInputError("the live host is an address such as 127.0.0.1", key="--live-host")

    @property
    def loopback(self) -> bool:
        """Whether only this machine can connect."""
        if self.host == "localhost":
            return True
        try:
            return ipaddress.ip_address(self.host).is_loopback
        except ValueError:
            return False


@dataclass(frozen=True, kw_only=True, slots=True)
class LiveScene:
    """What the 3-D view draws besides the frames.

    Parameters
    ----------
    sizes : tuple of (name, (3,) length, width, height in m)
        The modules, in column order (their hull boxes).
    cameras : tuple of Camera
        Camera cones (docking runs).
    welds : tuple of ((a, b), (3,) common point in a's body frame, m)
        The welds at the start.
    """

    sizes: tuple[tuple[str, tuple[float, float, float]], ...]
    cameras: tuple[Camera, ...] = ()
    welds: tuple[tuple[tuple[str, str], tuple[float, float, float]], ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """Module names in column order."""
        return tuple(name for name, _ in self.sizes)


def _vec3(v: Any) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def morphology_scene(morphology: Morphology) -> LiveScene:
    """The scene of a morphology: its modules' boxes and the welds at ``t = 0``."""
    return LiveScene(
        sizes=tuple((m.name, _vec3(m.size)) for m in morphology.modules),
        welds=tuple(((c.a, c.b), _vec3(c.r_a)) for c in morphology.connections),
    )


def docking_scene(scenario: DockingScenario) -> LiveScene:
    """The scene of a docking scenario: the vehicles' boxes and their cameras."""
    cams = tuple(
        Camera(vehicle=v.name, name=c.name, mounting_angle=c.mounting_angle, half_angle=c.half_angle,
               target=c.target)
        for v, c in scenario.cameras()
    )  # fmt: skip
    return LiveScene(sizes=tuple((v.name, _vec3(v.size)) for v in scenario.vehicles), cameras=cams)


def state_from_fields(fields: np.ndarray) -> State:
    """A module's (13,) state from its 16 ``trajectory.csv`` fields (:data:`murkit.results.MODULE_FIELDS`)."""
    f = np.asarray(fields, dtype=float)
    return np.concatenate([f[0:7], f[10:16]])


@cache
def _encoder(datatype: str) -> Callable[[Any], bytes]:
    """The CDR encoder of a datatype: mcap_ros2's, as :class:`mcap_ros2.writer.Writer` uses for run.mcap."""
    from mcap_ros2._dynamic import serialize_dynamic

    encode: Callable[[Any], bytes] = serialize_dynamic(datatype, msgs.msgdef(datatype))[datatype]
    return encode


def live_topics(names: Sequence[str]) -> list[tuple[str, str]]:
    """Every topic the live server sends for modules ``names``, with its datatype (module docstring)."""
    common = [("/tf_static", msgs.TF_MESSAGE), ("/scene", msgs.SCENE_UPDATE), ("/tf", msgs.TF_MESSAGE),
              ("/events", msgs.LOG)]  # fmt: skip
    return common + [(f"/{m}/{kind}", msgs.ODOMETRY) for m in names for kind in ("odom_ned", "odom")]


@dataclass(order=True)
class _Item:
    t: float
    seq: int
    kind: str = field(compare=False)
    payload: Any = field(compare=False)


class LiveServer:
    """A Foxglove WebSocket server showing one run while it runs (module docstring).

    Parameters
    ----------
    options : LiveOptions
    clock, sleep : callables
        Monotonic wall clock (s) and sleep (s); the real ones unless a test drives them.
    """

    def __init__(
        self,
        options: LiveOptions,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.options = options
        self._clock, self._sleep = clock, sleep
        self.start_ns = options.start_ns
        self._server: Any = None
        self._context: Any = None
        self._channels: dict[str, tuple[Any, Callable[[Any], bytes]]] = {}
        self._queue: list[_Item] = []
        self._seq = 0
        self._scene: LiveScene | None = None
        self._welds: dict[frozenset[str], tuple[tuple[str, str], tuple[float, float, float]]] = {}
        self._origin: tuple[float, float] | None = None  # (t, wall) of the pace's reference
        self._last_sample = -math.inf
        self._last_t = 0.0
        self._last_repeat = -math.inf
        self.sent = 0

    # --- the server -----------------------------------------------------------------------------------------
    def start(self, names: Sequence[str] = ()) -> str:
        """Start serving; returns the address to open in Foxglove (``ws://host:port``).

        Parameters
        ----------
        names : sequence of str
            The modules that will be shown: their channels (and the common ones) are made before the server
            accepts a client, so a client's first advertisement lists them all. (A channel made while a client
            is connected is advertised to it at once, and foxglove-sdk 0.30 may refuse a subscription that
            arrives within milliseconds of that advertisement as an unknown channel.)

        Raises
        ------
        MurkitInputError
            When ``foxglove-sdk`` is not installed (the message says how to install it) or the port cannot be
            bound (taken, or an address not of this machine).
        """
        try:
            import foxglove
        except ImportError:
            raise MurkitInputError(
                f"--live needs the foxglove-sdk package: {INSTALL_HINT}", key="--live"
            ) from None
        o = self.options
        self._context = foxglove.Context()
        for topic, datatype in live_topics(names):
            self._channel(topic, datatype)
        try:
            self._server = foxglove.start_server(
                name="murkit", host=o.host, port=o.port, context=self._context
            )
        except (RuntimeError, OSError) as err:  # the SDK: "FoxgloveError: Failed to bind port: ..."
            raise MurkitInputError(
                f"cannot serve on {o.host}:{o.port} ({err}); choose another with --live-port / --live-host",
                key="--live-port",
            ) from None
        if self.start_ns is None:
            self.start_ns = time.time_ns()
        return self.url

    @property
    def port(self) -> int:
        """The port served (the one the system picked for port 0)."""
        return int(self._server.port) if self._server is not None else self.options.port

    @property
    def url(self) -> str:
        """``ws://host:port`` of the server."""
        host = self.options.host
        return f"ws://{f'[{host}]' if ':' in host else host}:{self.port}"

    def close(self) -> None:
        """Stop the server (queued items not yet sent are dropped)."""
        if self._server is not None:
            self._server.stop()
            self._server = None
        self._queue.clear()

    def _channel(self, topic: str, datatype: str) -> tuple[Any, Callable[[Any], bytes]]:
        found = self._channels.get(topic)
        if found is None:
            import foxglove

            text = msgs.msgdef(datatype)
            schema = foxglove.Schema(name=datatype, encoding="ros2msg", data=text.encode())
            channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self._context)
            found = self._channels[topic] = (channel, _encoder(datatype))
        return found

    def _send(self, message: ros2.Message, ns: int) -> None:
        topic, datatype, body = message
        channel, encode = self._channel(topic, datatype)
        channel.log(encode(body), log_time=ns)
        self.sent += 1

    def ns(self, t: float) -> int:
        """Stamp of run time ``t`` (s), ns since the epoch (as in run.mcap: ``start + t``)."""
        return (self.start_ns or 0) + round(float(t) * 1e9)

    # --- what the run hands over ----------------------------------------------------------------------------
    def _push(self, t: float, kind: str, payload: Any) -> None:
        self._seq += 1
        heapq.heappush(self._queue, _Item(float(t), self._seq, kind, payload))

    def show(self, scene: LiveScene) -> None:
        """Set the scene (hulls, cameras, welds at the start); sent with the next samples and every second."""
        self._scene = scene
        self._welds = {frozenset(pair): (pair, point) for pair, point in scene.welds}
        self._last_repeat = -math.inf

    def sample(self, t: float, states: Mapping[str, State]) -> None:
        """Queue one sample: each module's (13,) state at run time ``t`` (s); sent by :meth:`pace`."""
        self._push(t, "sample", {name: np.array(x, dtype=float) for name, x in states.items()})

    def observer(self, names: Sequence[str], t_offset: float = 0.0) -> SampleObserver:
        """A simulator observer (:data:`~murkit.sim.recorder.SampleObserver`) that queues its samples.

        Parameters
        ----------
        names : sequence of str
            Module names in state order.
        t_offset : float
            Added to the simulator's times, s (a phase that starts later on the run's clock).
        """
        n = len(names)

        def observe(t: np.ndarray, X: np.ndarray) -> None:
            rows = np.asarray(X, dtype=float).reshape(-1, n, 13)
            for tk, row in zip(np.asarray(t, dtype=float), rows, strict=True):
                self.sample(float(tk) + t_offset, {name: row[i] for i, name in enumerate(names)})

        return observe

    def event(
        self,
        t: float,
        kind: str,
        between: Sequence[str] = (),
        point_a: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        """Queue an event at run time ``t`` (s): sent on ``/events``; a connect or disconnect updates the welds.

        Parameters
        ----------
        t : float
        kind : str
            ``connect``, ``disconnect``, ``docked``, ...
        between : sequence of str
            The modules concerned.
        point_a : (3,) sequence of float, optional
            For a connect, the common point in the first module's body frame, m (default its origin).
        """
        point = _vec3(point_a) if point_a is not None else (0.0, 0.0, 0.0)
        self._push(t, "event", (kind, tuple(between), point))

    # --- pacing and sending ---------------------------------------------------------------------------------
    def _due(self, t: float) -> float:
        if self._origin is None:
            self._origin = (t, self._clock())
        t0, wall0 = self._origin
        return wall0 + (t - t0) / self.options.speed

    def pace(self) -> None:
        """Send the queued items, each when the wall clock reaches its time at the pace (sleeps meanwhile)."""
        while self._queue:
            item = heapq.heappop(self._queue)
            wait = self._due(item.t) - self._clock()
            spacing = self.options.speed / MAX_RATE_HZ - RATE_SLACK_S
            if item.kind == "sample" and item.t < self._last_sample + spacing:
                continue  # over the rate: skipped (a later sample follows soon)
            if wait > 0.0:
                self._sleep(wait)
            self._last_t = item.t
            self._repeat()
            if item.kind == "sample":
                self._last_sample = item.t
                self._send_sample(item.t, item.payload)
            else:
                self._send_event(item.t, *item.payload)

    def _repeat(self, force: bool = False) -> None:
        """``/tf_static`` and the whole ``/scene`` (first time, then every :data:`REPEAT_PERIOD_S`)."""
        scene = self._scene
        now = self._clock()
        if scene is None or (not force and now - self._last_repeat < REPEAT_PERIOD_S):
            return
        self._last_repeat = now
        ns = self.ns(self._last_t)
        self._send(ros2.static_transforms(ns, scene.names), ns)
        entities = [ros2.hull_entity(ns, k, name, size) for k, (name, size) in enumerate(scene.sizes)]
        entities += [ros2.cone_entity(ns, cam) for cam in scene.cameras]
        entities += [ros2.weld_entity(ns, pair, point) for pair, point in self._welds.values()]
        self._send(("/scene", msgs.SCENE_UPDATE, {"deletions": [], "entities": entities}), ns)

    def _send_sample(self, t: float, states: Mapping[str, State]) -> None:
        ns = self.ns(t)
        self._send(ros2.pose_transforms(ns, [(name, x[0:3], x[3:7]) for name, x in states.items()]), ns)
        for name, x in states.items():
            for message in ros2.odometry_messages(ns, name, x[0:3], x[3:7], x[7:13]):
                self._send(message, ns)

    def _send_event(
        self, t: float, kind: str, between: tuple[str, ...], point: tuple[float, float, float]
    ) -> None:
        ns = self.ns(t)
        self._send(ros2.event_message(ns, Event(t=t, type=kind, between=between)), ns)
        if kind not in ("connect", "disconnect") or len(between) != 2:
            return
        pair = (between[0], between[1])
        key = frozenset(pair)
        if kind == "connect":
            self._welds[key] = (pair, point)
            update = {"deletions": [], "entities": [ros2.weld_entity(ns, pair, point)]}
        elif key in self._welds:
            update = ros2.weld_deletion(ns, self._welds.pop(key)[0])
        else:
            return
        self._send(("/scene", msgs.SCENE_UPDATE, update), ns)


class SimulationFeed:
    """Hands a :class:`~murkit.sim.simulation.Simulation`'s events to a live server and paces it.

    Use it as the run's progress bar (``sim.run_until(t, progress=feed)``): after every chunk it forwards the
    connect/disconnect events that happened and calls :meth:`LiveServer.pace`.

    Parameters
    ----------
    live : LiveServer
    sim : Simulation
        Built with ``observer=live.observer(names, t_offset)``.
    bar : object with ``update(seconds)``, optional
        A progress bar to update as well.
    t_offset : float
        Added to the simulator's times, s.
    """

    def __init__(self, live: LiveServer, sim: Simulation, bar: Any = None, t_offset: float = 0.0) -> None:
        self.live, self.sim, self.bar, self.t_offset = live, sim, bar, t_offset
        self._seen = len(sim.event_log)

    def update(self, seconds: float = 0.0) -> None:
        """Update the bar, forward the new events, send what is due (pacing the run)."""
        if self.bar is not None:
            self.bar.update(seconds)
        log = self.sim.event_log
        for entry in log[self._seen :]:
            a, b = entry["between"]
            point = None
            if entry["type"] == "connect":
                conn = next((c for c in self.sim.connections if (c.a, c.b) == (a, b)), None)
                point = conn.r_a if conn is not None else None
            self.live.event(float(entry["t"]) + self.t_offset, entry["type"], (a, b), point)
        self._seen = len(log)
        self.live.pace()


class DockingFeed:
    """Hands a docking run's samples (:class:`~murkit.docking.run.DockingRun`) to a live server and paces it.

    Call :meth:`update` after every ``run.step()``: the sample's ``trajectory.csv`` fields become the live
    sample, each newly captured pair a ``docked`` event.

    Parameters
    ----------
    live : LiveServer
    scenario : DockingScenario
        Its vehicles' boxes and cameras become the scene.
    to_row : callable, optional
        ``to_row(vehicle, fields) -> fields``: what the result folder writes for a vehicle's 16 fields (the
        demo moves the docking port to the centre of mass); default as they are.
    """

    def __init__(
        self,
        live: LiveServer,
        scenario: DockingScenario,
        to_row: Callable[[str, np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.live, self.to_row = live, to_row
        self._docked: set[tuple[str, str]] = set()
        live.show(docking_scene(scenario))

    def update(self, run: Any, sample: Any) -> None:
        """Queue the sample just run (``sample = run.step()``) and its captures, send what is due."""
        fields = run.last_module_states
        if self.to_row is not None:
            fields = {v: self.to_row(v, f) for v, f in fields.items()}
        self.live.sample(sample.t, {v: state_from_fields(f) for v, f in fields.items()})
        for pair, t in run.capture.docked_at.items():
            if pair not in self._docked:
                self._docked.add(pair)
                self.live.event(t, "docked", pair)
        self.live.pace()
