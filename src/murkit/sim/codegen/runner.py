"""Running a compiled morphology: k steps per call, in CasADi's virtual machine or in compiled C.

:class:`StepRunner` integrates up to ``k`` steps per call with per-step command rows, checks the weld
residuals every ``check_every`` steps and projects (or stops where the caller projects), and stops at a
non-finite state: in C through ``murkit_advance`` (:mod:`murkit.sim.codegen.driver`), in the virtual machine
through the one Python loop :func:`murkit.sim.stepping.advance_steps`. With ``codegen="auto"`` it loads the
library from the cache when one is there and otherwise compiles when the run pays for it
(:mod:`murkit.sim.codegen.policy`). The library of a morphology kind takes the parameters as an input, so its
C source is generated once per kind in a process and a library once loaded serves every runner of that kind
(the sweep's samples). C generation runs inside :func:`murkit.interrupt.polled_interrupts`, and
the compiler child is stopped on a SIGINT/SIGTERM (:mod:`murkit.sim.codegen.cache`): the run then goes on in
the virtual machine to the end of its chunk, where the signal is raised.
"""

from __future__ import annotations

import subprocess
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from murkit.errors import SolverError
from murkit.interrupt import pending_signal, phase, polled_interrupts
from murkit.sim.codegen import policy
from murkit.sim.codegen.batch import PreStepped
from murkit.sim.codegen.binding import CLibrary, ptr
from murkit.sim.codegen.cache import (
    CompileInterrupted,
    cache_dir,
    cached_library,
    compile_library,
    find_compiler,
)
from murkit.sim.codegen.driver import generate_source
from murkit.sim.codegen.graph import CompiledStepper
from murkit.sim.stepping import advance_steps

CODEGEN_MODES = ("auto", "always", "never")

_SOURCES: dict[str, str] = {}
"""C source of each morphology kind generated in this process (:attr:`CompiledStepper.kind`)."""
_LIBRARIES: dict[str, CLibrary] = {}
"""The libraries loaded in this process, by path (loaded once: ``dlopen`` would return the same one)."""
_KIND_LIBRARIES: dict[tuple[str, str, str], CLibrary] = {}
"""The trusted library loaded from the cache for each (kind, cache folder, compiler) in this process: a later
runner of the kind (the next sample of a sweep) takes it without hashing the source and the library again."""
ENGINES = ("numpy", "vm", "c")
"""Engine names of :func:`engine_summary`: the NumPy reference, CasADi's virtual machine, compiled C."""


@dataclass
class StepRunner:
    """Runs a :class:`CompiledStepper`: k steps per call, in CasADi's virtual machine or compiled C.

    Attributes
    ----------
    stepper : CompiledStepper
    codegen : ``"auto"``, ``"always"`` or ``"never"``
    mode : ``"vm"`` or ``"c"``
    compile_time : float
        Seconds spent generating and compiling C (0 on a cache hit).
    cache_hit : bool or None
        Whether the library came from the cache (None while no library is loaded).
    vm_time : float
        Seconds spent stepping in the virtual machine (recorded outputs included).
    vm_steps, c_steps : int
        Steps run in the virtual machine and in C.
    end_step : int or None
        The step the run is to reach (:meth:`murkit.sim.Simulation.run_until`), for the ``"auto"`` decision;
        None when not known.
    chunk_max : int
        Most steps per :meth:`advance` call.
    projections : int
        Drift projections done inside :meth:`advance` so far.
    prestepped_chunks : int
        Chunks :meth:`advance` served from a plan stepped ahead in a group (:meth:`preload`).
    out : (chunk_max, 13n) array
        States after each step of the last :meth:`advance` call.
    energy_out : (chunk_max, 3n) array
        With an energy stepper: the work increments of each step of the last :meth:`advance` call (thrusters,
        external, dissipated per module, J); zeros otherwise.
    """

    stepper: CompiledStepper
    codegen: str = "auto"
    chunk_max: int = 256
    mode: str = "vm"
    compile_time: float = 0.0
    cache_hit: bool | None = None
    vm_time: float = 0.0
    vm_steps: int = 0
    c_steps: int = 0
    end_step: int | None = None
    projections: int = 0
    prestepped_chunks: int = 0
    _source: str | None = field(default=None, repr=False)
    _expected: float | None = field(default=None, repr=False)
    _lib: CLibrary | None = field(default=None, repr=False)
    _bufs: dict[str, Any] = field(default_factory=dict, repr=False)
    _p: dict[str, int] = field(default_factory=dict, repr=False)
    _failed: bool = False
    _prestepped: PreStepped | None = field(default=None, repr=False)
    _vm_specs: dict[str, tuple[Any, list[Any], list[Any]]] = field(default_factory=dict, repr=False)
    _vm_bound: dict[str, Any] = field(default_factory=dict, repr=False)
    out: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    energy_out: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)

    def __post_init__(self) -> None:
        if self.codegen not in CODEGEN_MODES:
            raise ValueError(f"codegen must be one of {CODEGEN_MODES}")
        st = self.stepper
        n, n_u = st.n_modules, sum(st.n_thrusters)
        n_in = n_u + st.n_voltages  # the packed command: PWM, then supply voltages
        chunk_max = self.chunk_max
        b = self._bufs
        b["x"], b["w"], b["u"], b["xn"] = (
            np.zeros(13 * n),
            np.zeros(6 * n),
            np.zeros(max(1, n_in)),
            np.zeros(13 * n),
        )
        b["r"], b["info"] = np.zeros(4), np.zeros(6)
        b["P"] = np.array(st.params, dtype=float) if st.params.size else np.zeros(1)
        b["X0"], b["W"], b["U"] = (
            np.zeros(13 * n),
            np.zeros((chunk_max, 6 * n)),
            np.zeros((chunk_max, max(1, n_in))),
        )
        self.out = np.zeros((chunk_max, 13 * n))
        self.energy_out = np.zeros((chunk_max, 3 * n))
        b["e"] = np.zeros(3 * n)
        self._p = {key: ptr(b[key]) for key in ("X0", "W", "U", "info", "P")} | {
            "out": ptr(self.out),
            "energy": ptr(self.energy_out),
        }
        b["th"], b["fc"], b["eul"], b["res4"] = (
            np.zeros(max(1, n_u)),
            np.zeros(6 * n),
            np.zeros(3 * n),
            np.zeros(4),
        )
        P = b["P"][: st.params.size]
        cmd = [b["x"], b["w"], b["u"][:n_in], P]
        # CasADi's buffers of each function, bound on first use (:meth:`_vm`): a runner in C needs the report only
        specs = self._vm_specs
        specs["step"] = (st.step_p, cmd, [b["xn"], b["e"]] if st.energy else [b["xn"]])
        specs["resid"] = (st.residual, [b["xn"]], [b["r"]])
        specs["out"] = (st.outputs, cmd, [b["th"][:n_u], b["fc"], b["eul"], b["res4"]])
        specs["report"] = (st.residual_report, [b["xn"]], [b["res4"]])
        if st.project is not None:
            specs["project"] = (st.project, [b["x"], P], [b["xn"]])
        if self.codegen == "always":
            self.compile()
        elif self.codegen == "auto":
            self.load_cached()

    def _vm(self, name: str) -> Any:
        """The trigger of a function's CasADi buffer (``step``, ``resid``, ``out``, ``report``, ``project``).

        Bound to the runner's arrays on first use (zero-copy: the trigger evaluates the function from and into
        them); a runner that steps and records in C binds only what it calls.
        """
        trigger = self._vm_bound.get(name)
        if trigger is None:
            fn, args, results = self._vm_specs[name]
            buf, trigger = fn.buffer()
            for j, arr in enumerate(args):
                buf.set_arg(j, memoryview(arr))
            for j, arr in enumerate(results):
                buf.set_res(j, memoryview(arr))
            self._vm_bound[name] = trigger
            self._vm_bound[f"{name}-buffer"] = buf  # the buffer must live as long as its trigger
        return trigger

    @property
    def library(self) -> CLibrary | None:
        """The compiled library this runner steps in (None while it runs in the virtual machine)."""
        return self._lib

    @property
    def expected_compile_time(self) -> float:
        """Expected seconds to generate and compile C for this morphology (:mod:`~murkit.sim.codegen.policy`)."""
        if self._expected is None:
            self._expected = policy.expected_compile_time(self.stepper.code_size, cache_dir())
        return self._expected

    def _generated(self) -> str:
        """The C source (generated once; C++ work, so signals are polled around it)."""
        if self._source is None:
            kind = self.stepper.kind
            if kind and kind in _SOURCES:
                self._source = _SOURCES[kind]
                return self._source
            with polled_interrupts(), phase("codegen"):
                self._source = generate_source(self.stepper)
            if kind:
                _SOURCES[kind] = self._source
        return self._source

    def load_cached(self) -> bool:
        """Load the library from the cache when one is there (nothing is compiled); whether C is now in use."""
        if self._lib is not None:
            return True
        compiler = find_compiler()
        if compiler is None:
            return False
        kind = self.stepper.kind
        memo = (kind, str(cache_dir()), compiler) if kind else None
        lib = _KIND_LIBRARIES.get(memo) if memo is not None else None
        try:
            if lib is None:
                path = cached_library(self._generated(), compiler)
                if path is None:
                    return False
                lib = _load(path)
                if memo is not None:
                    _KIND_LIBRARIES[memo] = lib
        except OSError:
            return False
        self._lib = lib
        self.mode, self.cache_hit = "c", True
        return True

    def compile(self) -> bool:
        """Generate and compile C (or load it from the cache); False (and a warning) when impossible.

        A SIGINT/SIGTERM during C generation or compilation stops it (the compiler child is killed) and
        returns False without a warning, the signal still pending (inside a deferred block) or raised.
        """
        if self._lib is not None:
            return True
        if self._failed:
            return False
        compiler = find_compiler()
        if compiler is None:
            self._failed = True
            warnings.warn(
                "no C compiler found: the simulator stays in CasADi's virtual machine", stacklevel=2
            )
            return False
        start = time.perf_counter()
        try:
            source = self._generated()
            if pending_signal() is not None:  # inside a deferred block: the run ends at its end
                return False
            path, seconds = compile_library(source, compiler)
            self._lib = _load(path)
        except CompileInterrupted:
            return False
        except (OSError, subprocess.SubprocessError) as err:
            self._failed = True
            warnings.warn(f"C compilation failed ({err}); staying in the virtual machine", stacklevel=2)
            return False
        self.compile_time = time.perf_counter() - start
        self.cache_hit = seconds == 0.0
        self.mode = "c"
        if not self.cache_hit:
            folder = cache_dir()
            if folder is not None:
                policy.record_compile(folder, self.stepper.code_size, self.compile_time)
        return True

    def preload(self, plan: PreStepped) -> None:
        """Serve the next chunks from a plan stepped ahead in a group (:func:`murkit.sim.codegen.batch.step_group`).

        :meth:`advance` takes each chunk from ``plan`` while the chunk asked for is the planned one
        (:meth:`~murkit.sim.codegen.batch.PreStepped.matches`); at the first other chunk the plan is dropped and
        the runner steps itself.

        Parameters
        ----------
        plan : PreStepped
        """
        self._prestepped = plan

    def _serve(
        self, x0: np.ndarray, W: np.ndarray, U: np.ndarray, k: int, check_every: int, offset: int, tol: float
    ) -> tuple[int, np.ndarray] | None:
        """The planned chunk (states, work, info copied into the runner's buffers), or None off the plan."""
        plan = self._prestepped
        if plan is None:
            return None
        if not plan.matches(x0, W, U, k, check_every, offset, tol):
            self._prestepped = None
            return None
        c = plan.next
        done = int(plan.dones[c])
        if done < 0:
            self._prestepped = None
            raise SolverError("the compiled RK4 step reported a failure (CasADi function returned an error)")
        self.out[:done] = plan.X[offset : offset + done]
        if plan.E is not None:
            self.energy_out[:done] = plan.E[offset : offset + done]
        info = self._bufs["info"]
        info[:] = plan.info[c]
        plan.next += 1
        self.prestepped_chunks += 1
        if done != k or plan.next == len(plan.dones):  # stopped or projects here, or all served: freed
            self._prestepped = None
        self.projections += int(info[3])
        self.c_steps += done
        return done, info

    def _compile_pays(self, s0: int) -> bool:
        """The ``"auto"`` decision at step ``s0`` of the run (:func:`murkit.sim.codegen.policy.compile_pays`)."""
        left = None if self.end_step is None else max(0, self.end_step - s0)
        return policy.compile_pays(left, self.vm_time, self.vm_steps, self.expected_compile_time)

    def advance(
        self,
        x0: np.ndarray,
        W: np.ndarray,
        U: np.ndarray,
        k: int,
        *,
        check_every: int = 0,
        check_offset: int = 0,
        tol: float = np.inf,
    ) -> tuple[int, np.ndarray]:
        """Integrate up to ``k`` (<= ``chunk_max``) steps from ``x0``, checking and projecting the welds.

        The state after each step is written to the rows of :attr:`out` (projected where a projection was done).

        Parameters
        ----------
        x0 : (13n,) state
        W : (6n,) held wrenches or (k, 6n) one row per step
        U : (n_in,) held commands or (k, n_in) one row per step: PWM (us), then the supply voltages (V) of
            ``stepper.n_voltages`` modules
        k : int
        check_every, check_offset : int
            Evaluate the weld residual after step ``j`` when ``(check_offset + j + 1) % check_every == 0``
            (0: never); above ``tol`` project the state (without a projection function, stop there instead).
        tol : float

        Returns
        -------
        steps : int
            Steps done (< k when stopped for a projection by the caller or at a non-finite state).
        info : (6,) array
            Worst position (m) and angle (rad) residual before a projection, non-finite flag, projections done,
            last quick residual (position, attitude).
        """
        if k > self.chunk_max:
            raise ValueError(f"at most {self.chunk_max} steps per call")
        if self._lib is None and self.codegen == "auto" and self._compile_pays(check_offset):
            self.compile()
        served = self._serve(x0, W, U, k, check_every, check_offset, tol)
        if served is not None:
            return served
        b = self._bufs
        info = b["info"]
        if self._lib is not None:
            p = self._p
            b["X0"][:] = x0
            if W.ndim == 1:
                b["W"][0] = W
            else:
                b["W"][:k] = W[:k]
            n_u = U.shape[-1]
            if n_u:
                if U.ndim == 1:
                    b["U"][0] = U
                else:
                    b["U"][:k] = U[:k]
            ws = 0 if W.ndim == 1 else W.shape[1]
            us = 0 if U.ndim == 1 else b["U"].shape[1]
            done = self._lib.advance(
                p["X0"], p["W"], ws, p["U"], us, k, check_every, check_offset, tol, p["out"], p["info"],
                p["energy"], p["P"],
            )  # fmt: skip
            if done < 0:
                raise SolverError(
                    "the compiled RK4 step reported a failure (CasADi function returned an error)"
                )
            self.projections += int(info[3])
            self.c_steps += int(done)
            return int(done), info
        start = time.perf_counter()
        kernel = _VmKernel(self, W, U)
        done = advance_steps(
            kernel, x0, k, self.out, self.energy_out if self.stepper.energy else None, info,
            check_every=check_every, check_offset=check_offset, tol=tol,
        )  # fmt: skip
        self.vm_time += time.perf_counter() - start
        self.vm_steps += int(done)
        self.projections += int(info[3])
        return done, info

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Weld residuals of one state (4,): position m, angle rad and their rates (``residual_report``).

        Parameters
        ----------
        x : (13n,) state
        """
        b = self._bufs
        b["xn"][:] = x
        self._vm("report")()
        return np.array(b["res4"])

    def outputs(self, X: np.ndarray, W: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, ...]:
        """Recorded quantities at m sample states.

        Parameters
        ----------
        X : (m, 13n) states
        W : (m, 6n) wrenches held at each sample
        U : (m, n_in) packed commands at each sample: PWM (us), then supply voltages (V)

        Returns
        -------
        thrusts : (m, n_thr) N
        f_c : (m, 6n) constraint wrenches in {b}
        euler : (m, 3n) roll, pitch, yaw of each module, rad
        residuals : (m, 4) weld residuals (position m, angle rad, their rates)
        """
        m = X.shape[0]
        n = self.stepper.n_modules
        n_u = sum(self.stepper.n_thrusters)
        n_in = n_u + self.stepper.n_voltages
        TH, FC = np.zeros((m, n_u)), np.zeros((m, 6 * n))
        EUL, RES = np.zeros((m, 3 * n)), np.zeros((m, 4))
        if m == 0:
            return TH, FC, EUL, RES
        b, p = self._bufs, self._p
        if self._lib is not None:
            Xc, Wc = np.ascontiguousarray(X), np.ascontiguousarray(W)
            Uc = np.ascontiguousarray(U) if n_in else b["u"]
            flag = self._lib.outputs(
                ptr(Xc), ptr(Wc), Wc.shape[1], ptr(Uc), n_in, m, ptr(TH) if n_u else ptr(b["th"]), ptr(FC),
                ptr(EUL), ptr(RES), p["P"],
            )  # fmt: skip
            if flag:
                raise SolverError(
                    "the compiled outputs reported a failure (CasADi function returned an error)"
                )
            return TH, FC, EUL, RES
        start = time.perf_counter()
        evaluate = self._vm("out")
        for j in range(m):
            b["x"][:] = X[j]
            b["w"][:] = W[j]
            if n_in:
                b["u"][:n_in] = U[j]
            evaluate()
            TH[j] = b["th"][:n_u]
            FC[j] = b["fc"]
            EUL[j] = b["eul"]
            RES[j] = b["res4"]
        self.vm_time += time.perf_counter() - start
        return TH, FC, EUL, RES


def _load(path: Path) -> CLibrary:
    """The library at ``path``, loaded (and checked, :class:`CLibrary`) once per process."""
    key = str(path)
    lib = _LIBRARIES.get(key)
    if lib is None:
        lib = _LIBRARIES[key] = CLibrary(path)
    return lib


class _VmKernel:
    """The :class:`~murkit.sim.stepping.StepKernel` of a runner in CasADi's virtual machine (zero-copy buffers)."""

    def __init__(self, runner: StepRunner, W: np.ndarray, U: np.ndarray) -> None:
        b = runner._bufs
        self.b = b
        self.W, self.U = W, U
        self.n_u = U.shape[-1] if U.ndim else 0
        self.energy = runner.stepper.energy
        self.can_project = runner.stepper.project is not None
        self._step, self._resid = runner._vm("step"), runner._vm("resid")
        self._report = runner._vm("report")
        self._project = runner._vm("project") if self.can_project else None
        if W.ndim == 1:
            b["w"][:] = W
        if U.ndim == 1 and self.n_u:
            b["u"][: self.n_u] = U

    def step(self, j: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        b = self.b
        if self.W.ndim == 2:
            b["w"][:] = self.W[j]
        if self.U.ndim == 2 and self.n_u:
            b["u"][: self.n_u] = self.U[j]
        b["x"][:] = x
        self._step()
        return b["xn"], (b["e"] if self.energy else None)

    def quick_residual(self, x: np.ndarray) -> tuple[float, float]:
        b = self.b
        if x is not b["xn"]:
            b["xn"][:] = x
        self._resid()
        return float(b["r"][0]), float(b["r"][1])

    def report_residual(self, x: np.ndarray) -> tuple[float, float]:
        b = self.b
        if x is not b["xn"]:
            b["xn"][:] = x
        self._report()
        return float(b["res4"][0]), float(b["res4"][1])

    def project(self, x: np.ndarray) -> np.ndarray | None:
        if self._project is None:
            return None
        b = self.b
        b["x"][:] = x
        self._project()
        return np.asarray(b["xn"])


def engine_summary(runners: list[StepRunner], numpy_used: bool) -> dict[str, object]:
    """What ``summary.json`` says of the engines of a run (issue 17, build item 1).

    Parameters
    ----------
    runners : list of StepRunner
        The compiled runners of the run's connection sets.
    numpy_used : bool
        Whether the NumPy reference ran a connection set.

    Returns
    -------
    dict
        ``engine``: the engines that ran steps, in the order of :data:`ENGINES` joined by ``+`` (``"c"``,
        ``"vm"``, ``"vm+c"`` when a run compiled on the way, ``"numpy"``); ``compile_time_s``: seconds spent
        generating and compiling C in this run (0 on cache hits); ``compile_cache_hit``: True when every
        library used came from the cache, False when one was compiled, None when none was used.
    """
    used = {"numpy"} if numpy_used else set()
    for r in runners:
        used |= {"vm"} if r.vm_steps else set()
        used |= {"c"} if r.c_steps else set()
    if not used:  # no step yet: the engines ready to run
        used = {"c" if r.mode == "c" else "vm" for r in runners} or {"numpy"}
    libs = [r.cache_hit for r in runners if r.cache_hit is not None]
    return {
        "engine": "+".join(e for e in ENGINES if e in used),
        "compile_time_s": float(sum(r.compile_time for r in runners)),
        "compile_cache_hit": all(libs) if libs else None,
    }
