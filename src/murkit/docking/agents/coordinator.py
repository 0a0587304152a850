"""The coordinator of a multi-process docking run: agents as OS processes over Zenoh (issue 8, items 1-3).

:class:`ProcessDockingController` is a :class:`murkit.docking.transport.DockingController`, so
:class:`murkit.docking.run.DockingRun` drives it exactly as it drives the in-process controller: the
run keeps the plant and the capture detection, and at every sample the controller publishes each vehicle's
measured state on Zenoh and collects the agents' reports (inputs, plans, timings, link statistics). The
agents (:mod:`murkit.docking.agents.agent_process`) negotiate with each other directly.

Lifecycle: the agents are started in their own process groups (:mod:`murkit.docking.agents.processes`) and must
come up within ``startup_timeout_s``. During the run an agent that exits is reported (its exit status and the
end of its log) and one that does not report a sample within ``sample_timeout_s`` is declared stuck and killed;
either way its vehicle gets zero input from then on (its thrusters stop) and the run goes on, so its
neighbours' reactions (hold, lost link) are recorded. :meth:`ProcessDockingController.close` stops everything
(stop message, ``SIGTERM``, ``SIGKILL``, reap) and is also called on garbage collection and at interpreter exit.

Trust (decision 009): the coordinator makes the run's secret and hands it to each agent with its configuration
on standard input; every message is sealed with it (:mod:`murkit.docking.agents.auth`) and every report checked
(:mod:`murkit.docking.agents.reports`). A message that fails either is dropped as if lost and counted
(:meth:`ProcessDockingController.refused_messages`).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import queue
import secrets
import shutil
import sys
import tempfile
import threading
import time
import weakref
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from murkit.docking.agents import wire
from murkit.docking.agents.agent_process import AgentConfig
from murkit.docking.agents.auth import (
    COORDINATOR,
    REASON_SCHEMA,
    MessageAuth,
    Refused,
    derived_password,
    new_secret,
)
from murkit.docking.agents.network import NetworkSpec, default_network, directed_links
from murkit.docking.agents.processes import (
    describe_exit,
    exit_status,
    has_exited,
    kill_group,
    log_tail,
    spawn,
    stop_group,
)
from murkit.docking.agents.reports import AgentHandle, check_report, check_status, control_output
from murkit.docking.agents.zenoh_transport import (
    TransportError,
    ZenohNode,
    ZenohSettings,
    free_ports,
    mesh_settings,
    router_settings,
    with_password,
    write_users_file,
)
from murkit.docking.setup import DockingScenario
from murkit.docking.transport import ControlOutput

AGENT_MODULE = "murkit.docking.agents.agent_process"
"""Module run by every agent process (``python -m``)."""
PING_COUNT = 50
"""Round trips measured per agent at start-up."""
PING_BYTES = 2048
"""Payload of a round-trip probe, bytes (about one negotiation message of Table P7)."""
STOP_GRACE_S = 3.0
"""Wall time an agent gets to exit after the stop message (and again after SIGTERM), s."""


class AgentStartupError(RuntimeError):
    """The agents did not come up (one exited, or the start-up timeout passed); the message says which."""


@dataclass(kw_only=True, slots=True)
class SampleLog:
    """What the coordinator recorded about one sample beyond :class:`ControlOutput`."""

    sample: int
    reports: dict[str, dict[str, Any]]
    alive: dict[str, bool]
    multiplier_divergence: float
    wall: float


class ProcessDockingController:
    """The distributed docking MPC with one OS process per vehicle, over Zenoh (module docstring).

    Parameters
    ----------
    scenario : DockingScenario
    network : NetworkSpec, optional
        Faults, timeouts and message encoding (perfect links and defaults when omitted).
    router : str, optional
        Zenoh router endpoint (``tcp/HOST:PORT``): every process becomes a client of it. Default: a peer mesh
        on loopback.
    log_dir : path, optional
        Where the agents' logs go (``<name>.log``); by default a temporary folder, removed by :meth:`close`.
    env : mapping, optional
        Environment of the agent processes (the coordinator's by default).

    Raises
    ------
    AgentStartupError
        When the Zenoh session cannot be opened (e.g. no router at ``router``) or an agent does not come up;
        everything started is stopped first.
    """

    label = "distributed"

    def __init__(
        self,
        scenario: DockingScenario,
        network: NetworkSpec | None = None,
        *,
        router: str | None = None,
        log_dir: str | os.PathLike[str] | None = None,
        env: Mapping[str, str] | None = None,
    ) -> None:
        self.scenario = scenario
        self.network = network or default_network(scenario)
        self.router = router
        self.names = scenario.vehicle_names()
        self.rounds = scenario.controller.rounds
        self.horizon = scenario.controller.horizon
        self.codec = wire.LinkCodec(self.names, self.network.precision, self.network.fields)
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if log_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="murkit-agents-")
            log_dir = self._tmp.name
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._env = dict(env) if env is not None else None
        self._secret = new_secret()  # to the agents on their standard input only (decision 009)
        self._auth = MessageAuth(self._secret, self.names, COORDINATOR)
        self._private = Path(tempfile.mkdtemp(prefix="murkit-zenoh-"))  # mode 0700: the Zenoh user file
        self.agents: dict[str, AgentHandle] = {}
        self.node: ZenohNode | None = None
        self._reports: queue.Queue[tuple[str, dict[str, Any]]] = queue.Queue()
        self._status: queue.Queue[dict[str, Any]] = queue.Queue()
        self._pongs: dict[str, dict[int, float]] = {n: {} for n in self.names}
        self._pong_cond = threading.Condition()
        self.round_trip: dict[str, list[float]] = {}
        self.failures: list[dict[str, Any]] = []
        self.log: list[SampleLog] = []
        self.endpoints: list[str] = []
        self._columns: list[str] = []
        self._closed = False
        self._interrupt = threading.Event()
        self._wall_start = 0.0
        self._wall_samples = 0.0
        self._finalizer = weakref.finalize(
            self, ProcessDockingController._cleanup, self.agents, self._private
        )
        try:
            self._start()
        except BaseException:
            self.close()
            raise

    # -- start-up ----------------------------------------------------------------------------------------------
    def _settings(self) -> tuple[ZenohSettings, list[ZenohSettings]]:
        """The coordinator's and the agents' Zenoh settings (a peer mesh authenticates with a run password)."""
        n = len(self.names)
        if self.router is not None:
            self.endpoints = [self.router]
            return router_settings(self.router), [router_settings(self.router) for _ in self.names]
        try:
            self.endpoints = [f"tcp/127.0.0.1:{p}" for p in free_ports(n + 1)]
        except OSError as err:
            raise AgentStartupError(f"cannot start the Zenoh peer mesh on loopback: {err}") from None
        password = derived_password(self._secret)
        users = self._private / "zenoh-users"
        write_users_file(users, password)
        mesh = [with_password(mesh_settings(self.endpoints, i), password, str(users)) for i in range(n + 1)]
        return mesh[0], mesh[1:]

    def _open_node(self, settings: ZenohSettings, prefix: str) -> ZenohNode:
        try:
            return ZenohNode(settings, prefix, self._auth, who="murkit dock: coordinator")
        except TransportError as err:
            if self.router is None:
                raise AgentStartupError(f"cannot start the Zenoh peer mesh on loopback: {err}") from None
            raise AgentStartupError(
                f"no Zenoh router answers at {self.router} (--router): {err}. Start the router first, or leave "
                "out --router to run the agents as a peer mesh on this machine"
            ) from None

    def _start(self) -> None:
        prefix = f"murkit/dock/{secrets.token_hex(6)}"
        coord_settings, agent_settings = self._settings()
        self.node = node = self._open_node(coord_settings, prefix)
        node.subscribe(self._on_report, "report", "*")
        node.subscribe(self._on_status, "status", "*")
        node.subscribe(self._on_pong, "pong", "*")
        for name in self.names:
            node.publisher("state", name)
        node.publisher("control")
        idle = self.network.timing.startup_timeout_s + 2.0 * self.network.timing.sample_timeout_s
        for name, settings in zip(self.names, agent_settings, strict=True):
            self._spawn(name, settings, prefix, idle)
        self._wait_ready()
        # every session is open and matched: the listeners have read the user file
        shutil.rmtree(self._private, ignore_errors=True)
        node.put(wire.encode_control(wire.CONTROL_START), "control")
        self._measure_round_trip()
        merged: list[str] = []
        for name in self.names:
            merged += [c for c in self.agents[name].columns if c not in merged]
        self._columns = merged
        self._wall_start = time.perf_counter()

    def _spawn(self, name: str, settings: ZenohSettings, prefix: str, idle: float) -> None:
        cfg = AgentConfig(
            name=name,
            scenario=self.scenario,
            network=self.network,
            zenoh=settings,
            prefix=prefix,
            parent_pid=os.getpid(),
            idle_timeout_s=idle,
            secret=self._secret,
        )
        log_path = self.log_dir / f"{name}.log"
        log_file = open(log_path, "wb")  # kept open for the child's lifetime, closed by close()
        proc = spawn([sys.executable, "-m", AGENT_MODULE], pickle.dumps(cfg), log_file, env=self._env)
        self.agents[name] = AgentHandle(
            name=name, proc=proc, log_path=log_path, log_file=log_file, pid=proc.pid
        )

    def _wait_ready(self) -> None:
        deadline = time.monotonic() + self.network.timing.startup_timeout_s
        assert self.node is not None
        while not all(a.ready for a in self.agents.values()):
            try:
                msg = self._status.get(timeout=0.05)
                self._handle_status(msg)
            except queue.Empty:
                pass
            for a in self.agents.values():
                if a.error is not None or has_exited(a.proc):
                    time.sleep(0.2)  # let its log be flushed
                    why = a.error or describe_exit(exit_status(a.proc))
                    raise AgentStartupError(
                        f"agent {a.name} (pid {a.pid}) failed during start-up: {why}\n"
                        f"--- end of {a.log_path} ---\n{log_tail(a.log_path)}"
                    )
            if time.monotonic() > deadline:
                late = [a.name for a in self.agents.values() if not a.ready]
                raise AgentStartupError(
                    f"agent(s) {', '.join(late)} not ready within {self.network.timing.startup_timeout_s} s "
                    f"(logs in {self.log_dir})"
                )
        unmatched = self.node.wait_matched(
            [("state", n) for n in self.names] + [("control",)], timeout=self.network.timing.startup_timeout_s
        )
        if unmatched:
            raise AgentStartupError(f"no subscriber for {', '.join(unmatched)}")

    def _measure_round_trip(self) -> None:
        """Ping every agent PING_COUNT times with PING_BYTES of payload; keeps the round-trip times, s."""
        assert self.node is not None
        payload = bytes(PING_BYTES)
        for seq in range(1, PING_COUNT + 1):
            t0 = time.perf_counter()
            self.node.put(wire.encode_control(wire.CONTROL_PING, seq, payload), "control")
            deadline = time.monotonic() + 2.0
            with self._pong_cond:
                while not all(seq in self._pongs[n] for n in self.names):
                    remaining = deadline - time.monotonic()
                    if remaining <= 0.0:
                        break
                    self._pong_cond.wait(remaining)
            for name in self.names:
                t = self._pongs[name].pop(seq, None)
                if t is not None:
                    self.round_trip.setdefault(name, []).append(t - t0)

    # -- Zenoh callbacks -----------------------------------------------------------------------------------------
    def _decode(self, key: str, data: bytes) -> tuple[str, dict[str, Any]] | None:
        """(vehicle of the key, decoded JSON), or None after counting an authentic but undecodable message."""
        assert self.node is not None
        relative = self.node.relative(key)
        try:
            return relative.split("/")[-1], wire.decode_json(data)
        except wire.WireError as err:
            self.node.refusals.add(relative, Refused(REASON_SCHEMA, str(err)))
            return None

    def _on_report(self, key: str, data: bytes) -> None:
        got = self._decode(key, data)
        if got is not None:
            self._reports.put(got)

    def _on_status(self, key: str, data: bytes) -> None:
        got = self._decode(key, data)
        if got is None:
            return
        try:
            check_status(got[1], got[0])
        except Refused as err:
            assert self.node is not None
            self.node.refusals.add(f"status/{got[0]}", err)
            return
        self._status.put(got[1])

    def _on_pong(self, key: str, data: bytes) -> None:
        t = time.perf_counter()
        name = key.split("/")[-1]
        with contextlib.suppress(wire.WireError):
            _kind, seq, _payload = wire.decode_control(data)
            with self._pong_cond:
                if name in self._pongs:
                    self._pongs[name][seq] = t
                self._pong_cond.notify_all()

    def _handle_status(self, msg: dict[str, Any]) -> None:
        a = self.agents.get(str(msg.get("name")))
        if a is None:
            return
        if msg.get("kind") == "ready":
            a.ready = True
            a.columns = [str(c) for c in msg.get("multiplier_columns", [])]
        elif msg.get("kind") == "error":
            a.error = str(msg.get("error"))

    # -- failures ----------------------------------------------------------------------------------------------
    def _fail(self, a: AgentHandle, sample: int, kind: str, reason: str) -> None:
        if a.failed is not None:
            return
        if kind == "stuck":
            code = kill_group(a.proc)
            reason += f"; killed ({describe_exit(code)})"
        else:
            code = stop_group(a.proc, grace=0.5)
        a.log_file.flush()
        a.failed = {
            "agent": a.name,
            "pid": a.pid,
            "sample": sample,
            "t": sample * self.scenario.controller.dt,
            "kind": kind,
            "reason": reason,
            "exit": describe_exit(code),
            "log": str(a.log_path),
            "log_tail": log_tail(a.log_path),
        }
        self.failures.append(a.failed)
        sys.stderr.write(f"murkit dock: agent {a.name} failed at sample {sample}: {reason}\n")

    def _drain_status(self) -> None:
        while True:
            try:
                self._handle_status(self._status.get_nowait())
            except queue.Empty:
                return

    def _check_processes(self, sample: int) -> None:
        self._drain_status()
        for a in self.agents.values():
            if a.alive and has_exited(a.proc):
                time.sleep(0.1)  # its last status message may still be on the way
                self._drain_status()
                detail = f" ({a.error})" if a.error else ""
                self._fail(a, sample, "crashed", f"{describe_exit(exit_status(a.proc))}{detail}")

    # -- one sample --------------------------------------------------------------------------------------------
    def _take_report(self, name: str, rep: dict[str, Any], sample: int) -> bool:
        """Whether an (authentic) report of ``name`` is the one of ``sample`` and usable; refusals are counted.

        A refused report is treated as lost: the coordinator goes on waiting for the agent's report.
        """
        a = self.agents.get(name)
        if a is None or rep.get("sample") != sample:
            return False  # a late report of an earlier sample: already replaced
        try:
            check_report(rep, self.scenario, name, sample)
        except Refused as err:
            assert self.node is not None
            self.node.refusals.add(f"report/{name}", err)
            return False
        a.refused = dict(rep["refused"])
        return True

    def refused_messages(self) -> dict[str, dict[str, int]]:
        """Messages refused so far, per receiving process (the coordinator's own and each agent's last report).

        Keys ``"<key kind>/<reason>"`` (reasons in :mod:`murkit.docking.agents.auth`); a refused message was
        dropped as if it were lost.
        """
        out = {COORDINATOR: self.node.refusals.counts() if self.node is not None else {}}
        out.update({name: dict(a.refused) for name, a in self.agents.items()})
        return out

    def multiplier_columns(self) -> list[str]:
        """Names of the multiplier summary entries (the agents' own, merged in vehicle order)."""
        return list(self._columns)

    def interrupt(self) -> None:
        """Ask the running (or next) :meth:`compute` to stop: it raises ``KeyboardInterrupt`` at its next poll.

        Safe from a signal handler: a sample is either finished or abandoned before anything is recorded.
        """
        self._interrupt.set()

    @property
    def interrupted(self) -> bool:
        """Whether :meth:`interrupt` was called."""
        return self._interrupt.is_set()

    def pid(self, name: str) -> int:
        """Process id of an agent."""
        return self.agents[name].pid

    def compute(self, sample: int, states: Mapping[str, np.ndarray]) -> ControlOutput:
        """Publish the measured states, collect the agents' reports of sample ``k``, return the inputs."""
        if self._closed or self.node is None:
            raise RuntimeError("the controller is closed")
        t0 = time.perf_counter()
        node = self.node
        if self._interrupt.is_set():
            raise KeyboardInterrupt
        self._check_processes(sample)
        for name, a in self.agents.items():
            if a.alive:
                node.put(wire.encode_state(sample, np.asarray(states[name], dtype=float)), "state", name)
        reports: dict[str, dict[str, Any]] = {}
        deadline = time.monotonic() + self.network.timing.sample_timeout_s
        while True:
            waiting = [a for a in self.agents.values() if a.alive and a.name not in reports]
            if not waiting:
                break
            try:
                name, rep = self._reports.get(timeout=0.05)
                if self._take_report(name, rep, sample):
                    reports[name] = rep
                continue
            except queue.Empty:
                pass
            if self._interrupt.is_set():
                raise KeyboardInterrupt
            self._check_processes(sample)
            if time.monotonic() > deadline:
                for a in waiting:
                    if a.alive:
                        self._fail(
                            a,
                            sample,
                            "stuck",
                            f"no report of sample {sample} within {self.network.timing.sample_timeout_s} s",
                        )
        out = control_output(self.scenario, self.agents, sample, states, reports)
        wall = time.perf_counter() - t0
        self._wall_samples += wall
        self.log.append(
            SampleLog(
                sample=sample,
                reports=reports,
                alive={n: a.alive for n, a in self.agents.items()},
                multiplier_divergence=_divergence(reports),
                wall=wall,
            )
        )
        return out

    # -- shutdown ----------------------------------------------------------------------------------------------
    @staticmethod
    def _cleanup(agents: dict[str, AgentHandle], private: Path) -> None:
        for a in agents.values():
            if a.proc.returncode is None:
                with contextlib.suppress(Exception):
                    kill_group(a.proc)
        shutil.rmtree(private, ignore_errors=True)

    def close(self) -> None:
        """Stop every agent (stop message, SIGTERM, SIGKILL; each reaped) and close the Zenoh session."""
        if self._closed:
            return
        self._closed = True
        if self.node is not None:
            with contextlib.suppress(Exception):
                self.node.put(wire.encode_control(wire.CONTROL_STOP), "control")
        deadline = time.monotonic() + STOP_GRACE_S
        for a in self.agents.values():
            if a.proc.returncode is None:
                stop_group(a.proc, grace=max(0.1, deadline - time.monotonic()))
            with contextlib.suppress(Exception):
                a.log_file.close()
        if self.node is not None:
            self.node.close()
        shutil.rmtree(self._private, ignore_errors=True)
        if self._tmp is not None:
            self._tmp.cleanup()
        self._finalizer.detach()

    def __enter__(self) -> ProcessDockingController:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- results -----------------------------------------------------------------------------------------------
    def round_trip_summary(self) -> dict[str, dict[str, float | int]]:
        """Round-trip time of a PING_BYTES probe per agent: median, p95, max (s) and count."""
        out: dict[str, dict[str, float | int]] = {}
        for name, times in self.round_trip.items():
            arr = np.asarray(times)
            out[name] = {
                "median_s": float(np.median(arr)),
                "p95_s": float(np.percentile(arr, 95)),
                "min_s": float(np.min(arr)),
                "max_s": float(np.max(arr)),
                "count": int(arr.size),
                "payload_bytes": PING_BYTES,
            }
        return out

    def link_statistics(self) -> dict[str, dict[str, Any]]:
        """Per directed link: messages and bits sent (sender's count) and what the link delivered (receiver's).

        ``bit_rate`` is bits sent per second of simulated time (what a real-time system needs),
        ``bit_rate_wall`` per second of this run's wall time.
        """
        n = len(self.log)
        sim_time = max(n, 1) * self.scenario.controller.dt
        wall = max(self._wall_samples, 1e-12)
        stats: dict[str, dict[str, Any]] = {}
        for a, b in directed_links(self.scenario):
            sent = sum(int(s.reports[a]["bits_sent"].get(b, 0)) for s in self.log if a in s.reports)
            msgs = sum(len(s.reports[a]["bits_per_round"]) for s in self.log if a in s.reports)
            recv: dict[str, int] = {}
            for s in self.log:
                if b in s.reports:
                    for k, v in s.reports[b]["received"].get(a, {}).items():
                        recv[k] = recv.get(k, 0) + int(v)
            stats[f"{a}->{b}"] = {
                "messages_sent": msgs,
                "bits_sent": sent,
                "bit_rate": sent / sim_time,
                "bit_rate_wall": sent / wall,
                "message_bytes": self.codec.size_bytes(self.horizon + 1),
                **recv,
            }
        return stats

    @property
    def wall_time_samples(self) -> float:
        """Wall time spent inside :meth:`compute`, s."""
        return self._wall_samples


def _divergence(reports: Mapping[str, Mapping[str, Any]]) -> float:
    """Largest difference between two agents' copies of the same multiplier summary entry (0: identical)."""
    values: dict[str, list[float]] = {}
    for rep in reports.values():
        for k, v in rep["multipliers"].items():
            values.setdefault(k, []).append(float(v))
    diffs = [max(v) - min(v) for v in values.values() if len(v) > 1]
    return float(max(diffs)) if diffs else 0.0
