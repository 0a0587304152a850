"""Hostile-input tests: print how many cases were tried and refused correctly, per area."""

from __future__ import annotations

from hostile import TALLY


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    areas = sorted({k.rsplit(".", 1)[0] for k in TALLY})
    if not areas:
        return
    terminalreporter.section("hostile inputs: cases tried / refused correctly")
    total_tried = total_ok = 0
    for area in areas:
        tried, ok = TALLY[f"{area}.tried"], TALLY[f"{area}.refused"]
        total_tried += tried
        total_ok += ok
        terminalreporter.write_line(f"{area:<28} {tried:6d} tried {ok:6d} refused correctly")
    terminalreporter.write_line(f"{'total':<28} {total_tried:6d} tried {total_ok:6d} refused correctly")
