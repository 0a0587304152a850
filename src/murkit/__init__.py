"""murkit: modelling, simulation, identification and docking control of modular underwater robots."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("murkit")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
