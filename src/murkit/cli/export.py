"""``murkit export urdf|sdf SOURCE -o FILE [--force]``: a morphology or a preset as a URDF or SDF model.

A thin layer over :func:`murkit.export.write_urdf` and :func:`murkit.export.write_sdf`. ``SOURCE`` is a
morphology scenario file, a preset file or a shipped preset's name; an existing ``FILE`` is refused unless
``--force``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

FORMATS: dict[str, str] = {"urdf": "write_urdf", "sdf": "write_sdf"}
"""Model format -> the writer in :mod:`murkit.export`."""

DESCRIPTION = """\\
Write a morphology (its modules welded together) or a single vehicle preset as a robot model:
  urdf   links with masses and inertias, fixed joints at the welds, hull boxes and thruster frames
         (ROS, RViz)
  sdf    the same for Gazebo, with the hydrodynamic coefficients and thrusters in the element names of
         gz-sim's Hydrodynamics and Thruster systems
SOURCE is a morphology scenario file, a preset file or a shipped preset's name (see 'murkit presets').
An existing FILE is refused unless --force."""
"""What ``murkit export --help`` says."""


def register(sub: Any) -> None:
    """Add the ``export`` subcommand."""
    parser = sub.add_parser(
        "export",
        help="write a morphology or a preset as a URDF or SDF (Gazebo) model",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("format", choices=tuple(FORMATS), metavar="urdf|sdf", help="model format")
    parser.add_argument(
        "source", metavar="SOURCE", help="morphology scenario file, preset file or preset name"
    )
    parser.add_argument("-o", "--output", required=True, metavar="FILE", help="the model file to write")
    parser.add_argument("--force", action="store_true", help="replace FILE if it exists")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the model; bad input raises :class:`murkit.errors.MurkitInputError` (exit status 2)."""
    import murkit.export
    from murkit.cli.file_kind import wrong_kind_error
    from murkit.errors import MurkitInputError

    out = Path(args.output)
    if out.is_dir():
        raise MurkitInputError(f"'{out}' is a folder: give the file to write", key="--output")
    if (out.exists() or out.is_symlink()) and not args.force:
        raise MurkitInputError(f"'{out}' exists; pass --force to replace it", key="--output")
    writer = getattr(murkit.export, FORMATS[args.format])
    try:
        written = writer(args.source, out, overwrite=args.force)
    except MurkitInputError as err:
        raise wrong_kind_error(args.source, ("morphology", "preset"), err) from None
    print(f"murkit export: {args.format.upper()} of {args.source} written to {written}")
    return 0
