"""``murkit report DIR``: HTML report (plots, 3-D replay), PNG figures and optional MCAP of a result."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from murkit.cli.common import add_mcap_arguments, mcap_options


def register(sub: Any) -> None:
    """Add the ``report`` subcommand."""
    parser = sub.add_parser(
        "report",
        help="self-contained report.html (plots, 3-D replay) and PNG figures from a result folder",
        description="Write DIR/report.html (one self-contained file, works offline) and DIR/figures/*.png "
        "from a murkit result folder (simulate, dock, demo or sweep).",
    )
    parser.add_argument("dir", metavar="DIR", help="result folder (trajectory.csv, summary.json, ...)")
    add_mcap_arguments(parser, where="DIR/run.mcap")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the report files and print where they are."""
    from murkit.cli.common import write_mcap_file
    from murkit.report import HTML_MAX_SAMPLES, load_result, render_report, write_figures
    from murkit.results import atomic_write_text

    options = mcap_options(args)
    # one streamed, peak-preserving read of the folder serves the page and the figures (bounded memory)
    data = load_result(args.dir, max_rows=HTML_MAX_SAMPLES)
    html_path = data.folder / "report.html"
    atomic_write_text(html_path, render_report(data))
    size_mb = html_path.stat().st_size / 1e6
    print(f"report:  {html_path} ({size_mb:.1f} MB, self-contained)")
    if not args.no_figures:
        figures = write_figures(args.dir, data=data)
        print(f"figures: {len(figures)} PNG files in {figures[0].parent}" if figures else "figures: none")
    if args.mcap:
        print(f"mcap:    {write_mcap_file(args.dir, None, options)} ({options['flavour']})")
    sys.stdout.flush()
    return 0
