"""murkit: modelling, simulation, identification and docking control of modular underwater robots."""

from typing import Any

__all__ = ["__version__"]


def __getattr__(name: str) -> Any:
    """``murkit.__version__``, looked up in the installed metadata on first use (PEP 562).

    ``importlib.metadata`` costs about 50 ms to import; a process that never asks for the version (the
    figure process of ``murkit simulate``) does not pay it.
    """
    if name != "__version__":
        raise AttributeError(f"module 'murkit' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        found = version("murkit")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
        found = "0.0.0+unknown"
    globals()["__version__"] = found
    return found
