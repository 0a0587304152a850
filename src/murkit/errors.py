"""User-facing error types: anything raised as a :class:`MurkitInputError` exits the CLI with status 2."""

from __future__ import annotations


class MurkitInputError(Exception):
    """Bad input from the user (file, key and reason are known). The CLI prints it and exits with status 2.

    Parameters
    ----------
    message : str
        What is wrong, in one sentence.
    file : str, optional
        The file the input came from.
    key : str, optional
        The key (dotted path) inside that file.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.key = key

    def with_context(self, *, file: str | None = None, key_prefix: str | None = None) -> MurkitInputError:
        """Return the same error with the file and/or a key prefix filled in."""
        key = self.key
        if key_prefix:
            key = f"{key_prefix}.{key}" if key else key_prefix
        err = type(self)(self.message, file=file or self.file, key=key)
        return err

    def __str__(self) -> str:
        where = []
        if self.file:
            where.append(f"file '{self.file}'")
        if self.key:
            where.append(f"key '{self.key}'")
        prefix = (", ".join(where) + ": ") if where else ""
        return prefix + self.message


class ParameterError(MurkitInputError):
    """A parameter value is invalid (non-positive mass, non-SPD inertia, NaN, wrong sign, ...)."""


class ScenarioError(MurkitInputError):
    """A scenario file is invalid (schema, unknown key, inconsistent poses, ...)."""


class DataError(MurkitInputError):
    """A data file (CSV, bag) is invalid (missing column, non-monotonic time, NaN, too few points)."""


class SolverError(RuntimeError):
    """A numerical solver failed in a way the caller must handle (not a user-input problem)."""
