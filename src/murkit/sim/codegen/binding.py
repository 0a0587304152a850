"""The ctypes binding of a compiled morphology (the exports of :mod:`murkit.sim.codegen.driver`)."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from murkit.sim.codegen.cache import trusted_library

_P = ctypes.c_void_p
_I = ctypes.c_longlong


class CLibrary:
    """The compiled step of one morphology, called through ctypes.

    Parameters
    ----------
    path : Path
        A library of :func:`murkit.sim.codegen.cache.compile_library`; it is loaded only when
        :func:`murkit.sim.codegen.cache.trusted_library` (checked again here, just before loading).

    Raises
    ------
    OSError
        For a library that is not trusted (or cannot be loaded).
    """

    def __init__(self, path: Path) -> None:
        if not trusted_library(path):
            raise OSError(f"refusing to load {path}: not a library murkit compiled (owner, mode or hash)")
        self.lib = ctypes.CDLL(str(path))
        self.advance = self.lib.murkit_advance
        self.advance.restype = _I
        self.advance.argtypes = [_P, _P, _I, _P, _I, _I, _I, _I, ctypes.c_double, _P, _P, _P, _P]
        self.advance_batch = self.lib.murkit_advance_batch
        self.advance_batch.restype = _I
        self.advance_batch.argtypes = [_I, _I, _P, _P, _P, _I, _P, _I, _I, _I, ctypes.c_double, _P, _I, _P, _P, _P,
                                       _P]  # fmt: skip
        self.outputs = self.lib.murkit_outputs
        self.outputs.restype = ctypes.c_int
        self.outputs.argtypes = [_P, _P, _I, _P, _I, _I, _P, _P, _P, _P, _P]


def ptr(a: np.ndarray) -> int:
    """Address of a contiguous array's data, for a ctypes call.

    Parameters
    ----------
    a : array
        C-contiguous float64 array (kept alive by the caller during the call).
    """
    return int(a.ctypes.data)
