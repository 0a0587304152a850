"""The compiler and the cache of compiled morphologies (issue 15, item 11: a planted library is never loaded).

Each library is keyed by the hash of its C source, the compiler, its version and :data:`CFLAGS`, so a
morphology compiles once per machine. The cache folder is ``$MURKIT_CACHE_DIR``, else
``~/.cache/murkit/codegen``, else ``$TMPDIR/murkit-codegen-<uid>``; murkit creates its folders private (0700)
and uses a folder only when it is a real directory owned by the caller that neither group nor others may
write (:func:`trusted_folder`). Next to each library the SHA-256 of its content is recorded when it is
compiled, and a library is loaded only when its content still has that hash and the file itself is the
caller's and not writable by others (:func:`trusted_library`); anything else is compiled afresh.

The compiler runs as a child in its own process group with its working files (the C source, the
compiler's own temporary files through ``TMPDIR``) in a private build folder inside the cache folder, which
is removed whatever the outcome (issue 15, items 8 and 13): after a success, a compiler error, a timeout, and
a SIGINT/SIGTERM, on which the whole group is killed at once (:func:`murkit.interrupt.pending_signal` is
polled, so this holds inside a deferred block too) and :class:`CompileInterrupted` raised.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import signal
import stat
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from murkit.interrupt import pending_signal, phase

#: C compiler flags: -O1 gives the same speed as -O2/-O3 on this straight-line code at a fraction of the
#: compile time; no fast-math (results must stay equal to the NumPy reference).
CFLAGS = ("-O1", "-fPIC", "-shared", "-fno-math-errno")

#: Libraries kept in the cache folder; beyond this the least recently modified are removed (a parameter sweep
#: compiles one library per distinct morphology).
CACHE_MAX_LIBRARIES = 256

#: Seconds the compiler may run.
COMPILE_TIMEOUT_S = 900

#: Seconds between two looks at the compiler child (and at a pending signal).
POLL_S = 0.02

BUILD_PREFIX = ".build-"
"""Prefix of the private build folders in the cache folder (removed after each compile)."""


class CompileInterrupted(Exception):
    """The compile was stopped because a SIGINT/SIGTERM arrived (the child is gone, nothing is left)."""


def trusted_folder(path: Path) -> bool:
    """Whether ``path`` is a directory (not a link) of the caller that neither group nor others may write.

    Parameters
    ----------
    path : Path

    Returns
    -------
    bool
    """
    try:
        st = os.lstat(path)
    except OSError:
        return False
    return (
        stat.S_ISDIR(st.st_mode)
        and st.st_uid == os.getuid()
        and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
        and os.access(path, os.W_OK)
    )


def _private_folder(path: Path) -> Path | None:
    """``path`` created private (0700, parents as needed) or as found, if :func:`trusted_folder`; else None."""
    try:
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            path.mkdir(mode=0o700, exist_ok=True)
            os.chmod(path, 0o700)
    except OSError:
        return None
    return path if trusted_folder(path) else None


def cache_dir() -> Path | None:
    """The folder of compiled morphologies, or None when no trusted folder is available (module docstring).

    Returns
    -------
    Path or None
        ``$MURKIT_CACHE_DIR``, else ``~/.cache/murkit/codegen``, else ``$TMPDIR/murkit-codegen-<uid>``: the
        first that exists or can be made and passes :func:`trusted_folder`.
    """
    env = os.environ.get("MURKIT_CACHE_DIR")
    candidates = [Path(env)] if env else [Path.home() / ".cache" / "murkit" / "codegen"]
    candidates.append(Path(tempfile.gettempdir()) / f"murkit-codegen-{os.getuid()}")
    for path in candidates:
        folder = _private_folder(path)
        if folder is not None:
            return folder
    return None


def find_compiler() -> str | None:
    """The C compiler (``$CC``, else gcc, cc or clang on the PATH), or None."""
    for cand in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if cand and shutil.which(cand):
            return cand
    return None


def library_key(source: str, compiler: str) -> str:
    """Cache key of a library: the hash of the source, the compiler, its version and :data:`CFLAGS`.

    Parameters
    ----------
    source : str
        C source.
    compiler : str
        C compiler command.
    """
    version = compiler_version(compiler)
    return hashlib.sha256("\n".join([source, compiler, version, *CFLAGS]).encode()).hexdigest()[:24]


@functools.lru_cache(maxsize=8)
def compiler_version(compiler: str) -> str:
    """What ``compiler --version`` prints (asked once per process and compiler: a cache lookup per run).

    Parameters
    ----------
    compiler : str
        C compiler command.
    """
    return subprocess.run(
        [compiler, "--version"], capture_output=True, text=True, check=False, stdin=subprocess.DEVNULL
    ).stdout


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _hash_file(lib: Path) -> Path:
    return lib.with_suffix(".sha256")


def trusted_library(lib: Path) -> bool:
    """Whether a cached library may be loaded (module docstring).

    It must be the caller's regular file, not writable by group or others, in a :func:`trusted_folder`, with
    a hash record of the same kind, and its content must have the SHA-256 recorded when murkit compiled it.

    Parameters
    ----------
    lib : Path
    """
    if not trusted_folder(lib.parent):
        return False
    try:
        st = os.lstat(lib)
        record = _hash_file(lib)
        rst = os.lstat(record)
        if not (stat.S_ISREG(st.st_mode) and stat.S_ISREG(rst.st_mode)):
            return False
        for s in (st, rst):
            if s.st_uid != os.getuid() or s.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
                return False
        return record.read_text().strip() == _sha256(lib)
    except OSError:
        return False


def cached_library(source: str, compiler: str, folder: Path | None = None) -> Path | None:
    """The cached library of this source and compiler, if one is there and :func:`trusted_library`; else None.

    Parameters
    ----------
    source : str
        C source (:func:`murkit.sim.codegen.driver.generate_source`).
    compiler : str
        C compiler command (:func:`find_compiler`).
    folder : Path or None
        Cache folder (default :func:`cache_dir`).
    """
    folder = cache_dir() if folder is None else folder
    if folder is None or not trusted_folder(folder):
        return None
    lib = folder / f"murkit_{library_key(source, compiler)}.so"
    return lib if lib.exists() and trusted_library(lib) else None


def _stop_requested() -> bool:
    """Whether a SIGINT/SIGTERM is pending (the default ``stop`` of :func:`compile_library`)."""
    return pending_signal() is not None


def compile_library(
    source: str,
    compiler: str,
    folder: Path | None = None,
    *,
    stop: Callable[[], bool] = _stop_requested,
) -> tuple[Path, float]:
    """Compile (or find in the cache) a shared library; returns its path and the seconds spent compiling.

    Parameters
    ----------
    source : str
        C source (:func:`murkit.sim.codegen.driver.generate_source`).
    compiler : str
        C compiler command (:func:`find_compiler`), called with :data:`CFLAGS` and ``-lm``.
    folder : Path or None
        Cache folder (default :func:`cache_dir`).
    stop : callable
        Polled while the compiler runs; True stops it (default: a SIGINT/SIGTERM is pending).

    Returns
    -------
    path : Path
        The shared library (a cached one only when :func:`trusted_library`).
    seconds : float
        Wall time spent compiling, s (0 on a cache hit).

    Raises
    ------
    OSError
        When no trusted cache folder is available.
    subprocess.CalledProcessError
        When the compiler fails.
    subprocess.TimeoutExpired
        When compiling takes more than :data:`COMPILE_TIMEOUT_S`.
    CompileInterrupted
        When ``stop`` said so (the compiler child is killed; nothing is left in the cache folder).
    """
    folder = cache_dir() if folder is None else folder
    if folder is None or not trusted_folder(folder):
        raise OSError("no private cache folder for compiled code (see murkit.sim.codegen.cache)")
    lib = folder / f"murkit_{library_key(source, compiler)}.so"
    if lib.exists() and trusted_library(lib):
        return lib, 0.0
    start = time.perf_counter()
    build = Path(tempfile.mkdtemp(prefix=BUILD_PREFIX, dir=folder))
    try:
        c_file = build / "murkit.c"
        c_file.write_text(source)
        tmp_lib, tmp_hash = build / lib.name, build / _hash_file(lib).name
        _run_compiler([compiler, *CFLAGS, str(c_file), "-o", str(tmp_lib), "-lm"], build, stop)
        os.chmod(tmp_lib, 0o700)
        tmp_hash.write_text(_sha256(tmp_lib) + "\n")
        os.chmod(tmp_hash, 0o600)
        _hash_file(lib).unlink(missing_ok=True)
        os.replace(tmp_lib, lib)
        os.replace(tmp_hash, _hash_file(lib))
    finally:
        shutil.rmtree(build, ignore_errors=True)
    _prune(folder, keep=lib)
    return lib, time.perf_counter() - start


def _run_compiler(cmd: list[str], build: Path, stop: Callable[[], bool]) -> None:
    """Run the compiler as a child in its own process group, its temporary files in ``build``.

    Parameters
    ----------
    cmd : list of str
        The command line.
    build : Path
        The private build folder (the child's working folder and ``TMPDIR``).
    stop : callable
        Polled every :data:`POLL_S`: True kills the child's process group and raises
        :class:`CompileInterrupted`.

    Raises
    ------
    subprocess.CalledProcessError, subprocess.TimeoutExpired, CompileInterrupted
    """
    env = {**os.environ, "TMPDIR": str(build), "TMP": str(build), "TEMP": str(build)}
    log = build / "compiler.log"
    with open(log, "wb") as out:
        child = subprocess.Popen(cmd, cwd=build, env=env, stdin=subprocess.DEVNULL, stdout=out,
                                 stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + COMPILE_TIMEOUT_S
    try:
        with phase("compile"):
            while child.poll() is None:
                if stop():
                    raise CompileInterrupted(f"compiler stopped by {_signal_name()}")
                if time.monotonic() > deadline:
                    raise subprocess.TimeoutExpired(cmd, COMPILE_TIMEOUT_S)
                try:
                    child.wait(timeout=POLL_S)
                except subprocess.TimeoutExpired:
                    pass
    finally:  # also on KeyboardInterrupt raised by a handler: the compiler never outlives the wait
        if child.poll() is None:
            _kill_group(child)
    if child.returncode != 0:
        text = log.read_text(errors="replace")[-4000:]
        raise subprocess.CalledProcessError(child.returncode, cmd, output=text)


def _kill_group(child: subprocess.Popen[bytes]) -> None:
    """SIGKILL the child's process group (the compiler driver and its cc1, as, ld) and reap the child."""
    try:
        os.killpg(child.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        child.kill()
    child.wait()


def _signal_name() -> str:
    signum = pending_signal()
    return signal.Signals(signum).name if signum is not None else "a signal"


def _prune(folder: Path, keep: Path) -> None:
    """Remove the oldest cached libraries (and their hash records) beyond ``CACHE_MAX_LIBRARIES``."""
    libs = sorted(folder.glob("murkit_*.so"), key=lambda p: p.stat().st_mtime if p.exists() else 0.0)
    for old in libs[: max(0, len(libs) - CACHE_MAX_LIBRARIES)]:
        if old != keep:
            old.unlink(missing_ok=True)
            _hash_file(old).unlink(missing_ok=True)
