"""The ``target`` section of docking scenarios: what it builds and what it refuses (issue 18, items 1 and 5).

Every refusal is a ScenarioError at the key that is wrong, with a did-you-mean where a name is a typo of a
known one (the rule of the other scenario files, murkit.formats.schema_errors.did_you_mean).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from murkit.docking.target import active_pairs, consensus_links, consensus_slots, pair_levels
from murkit.errors import ScenarioError
from murkit.formats.yaml_io import load_yaml
from murkit.scenario.docking import docking_scenario_from_dict

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
LINE = load_yaml(EXAMPLES / "docking-four-line.yaml")
BLOCK = load_yaml(EXAMPLES / "docking-2x2.yaml")
P7 = load_yaml(EXAMPLES / "docking-p7.yaml")


def _edit(doc: dict[str, Any], change: Callable[[dict[str, Any]], Any]) -> dict[str, Any]:
    out = copy.deepcopy(doc)
    change(out)
    return out


def test_line_builds_one_consensus_edge_per_pair_on_its_ports() -> None:
    """v2 is the head of v1.back-v2.front and the tail of v2.back-v3.front: two slots, its front port
    (facing 0 + π: opposite v1's back port, which faces π... within a whole turn) and its back port."""
    sc = docking_scenario_from_dict(LINE)
    assert [(e.tail, e.head, e.tail_slot, e.head_slot) for e in consensus_links(sc)] == [
        ("v1", "v2", 0, 0),
        ("v2", "v3", 1, 0),
        ("v3", "v4", 1, 0),
    ]
    v2 = consensus_slots(sc, "v2")
    np.testing.assert_allclose(v2[0].point, [0.23, 0.0])
    np.testing.assert_allclose(v2[1].point, [-0.23, 0.0])
    # head offset φ_front + π, shifted by a whole turn so that the initial facings are within ±π of opposite:
    # v1's back port faces 0 + π; v2's front 10° + (0 + π + 2πk): k = 0
    assert v2[0].offset == pytest.approx(math.pi)
    assert v2[1].offset == pytest.approx(math.pi)  # the tail's own facing, its back port's 180°
    assert len(sc.links) == 6  # no 'links' key: every two vehicles linked
    assert [c.ports for c in sc.capture] == [("back", "front")] * 3


def test_rendezvous_without_target_keeps_one_slot_at_the_dock_point() -> None:
    """P7 (no target): one slot, the dock point with no heading offset, and one edge per link (unchanged)."""
    sc = docking_scenario_from_dict(P7)
    assert [(e.tail, e.head, e.tail_slot, e.head_slot) for e in consensus_links(sc)] == [("v1", "v2", 0, 0)]
    (slot,) = consensus_slots(sc, "v1")
    assert slot.offset == 0.0 and not np.any(slot.point)


def test_tree_levels_follow_the_distance_from_the_root() -> None:
    """Breadth-first from v1: the line's pairs are levels 1, 2, 3; in the block v4 is two pairs from v1, so
    the pairs reaching it are level 2 (one of them closes the cycle). Each level opens when the lower ones are
    captured."""
    line = docking_scenario_from_dict(LINE)
    assert pair_levels(line) == (1, 2, 3)
    assert active_pairs(pair_levels(line), set()) == {0}
    assert active_pairs(pair_levels(line), {0}) == {0, 1}
    block = docking_scenario_from_dict(BLOCK)  # pairs v1-v2, v3-v4, v1-v3, v2-v4
    assert pair_levels(block) == (1, 2, 1, 2)
    assert active_pairs(pair_levels(block), {0}) == {0, 2}
    assert active_pairs(pair_levels(block), {0, 2}) == {0, 1, 2, 3}


REFUSED: dict[str, tuple[dict[str, Any], Callable[[dict[str, Any]], Any], str, str]] = {
    "unknown vehicle": (
        LINE, lambda d: d["target"]["pairs"][1].__setitem__(0, "v22.back"), "target.pairs[1][0]",
        "did you mean 'v2'?",
    ),
    "unknown port": (
        LINE, lambda d: d["target"]["pairs"][0].__setitem__(1, "v2.frnt"), "target.pairs[0][1]",
        "did you mean 'front'?",
    ),
    "no ports declared": (
        LINE, lambda d: d["vehicles"]["v3"].pop("ports"), "target.pairs[1][1]", "vehicles.v3.ports",
    ),
    "pair within a vehicle": (
        LINE, lambda d: d["target"]["pairs"].__setitem__(0, ["v1.back", "v1.front"]), "target.pairs[0]",
        "two different vehicles",
    ),
    "two pairs for two vehicles": (
        LINE, lambda d: d["target"]["pairs"].append(["v2.back", "v1.front"]), "target.pairs[3]",
        "one pair per two vehicles",
    ),
    "pair over no link": (
        LINE, lambda d: (d.__setitem__("links", [["v1", "v2"], ["v2", "v3"]]), d["vehicles"]["v4"].pop("cameras")),
        "target.pairs[2]", "not linked",
    ),
    "vehicle left out": (
        LINE, lambda d: d["target"]["pairs"].pop(), "target.pairs", "out of the formed part",
    ),
    "capture rules next to a target": (
        LINE, lambda d: d.__setitem__("capture", [{"between": ["v1", "v2"]}]), "capture", "target.capture",
    ),
    "6-DOF plant": (
        LINE, lambda d: d["simulation"].__setitem__("plant", "bluerov-6dof"), "target", "planar plant",
    ),
    "hulls too close": (
        LINE, lambda d: d["vehicles"]["v4"].__setitem__("initial", {"position": [2.0, -1.05], "yaw_deg": 139}),
        "vehicles.v4.initial.position", "v2 and v4",
    ),
    "pair hulls overlapping": (
        BLOCK, lambda d: (
            d["vehicles"]["v2"]["initial"].__setitem__("position", [2.0, -1.2]),
            d["vehicles"]["v4"]["initial"].__setitem__("yaw_deg", -30),
        ),
        "vehicles.v2.initial.position", "v1 and v2",
    ),
    "typo of a port key": (
        LINE, lambda d: d["vehicles"]["v1"]["ports"]["front"].__setitem__("facing_dge", 0),
        "vehicles.v1.ports.front.facing_dge", "did you mean 'facing_deg'?",
    ),
    "typo of a docking key": (
        P7, lambda d: d["controller"].__setitem__("kapa", 30), "controller.kapa", "did you mean 'kappa'?",
    ),
    "typo of a link end": (
        P7, lambda d: d["links"][0].__setitem__(1, "vv2"), "links[0][1]", "did you mean 'v2'?",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", list(REFUSED), ids=list(REFUSED))
def test_refused_at_the_key_with_the_reason(case: str) -> None:
    """Each bad target is refused at its key; names close to a known one get a did-you-mean.

    "hulls too close": v4 placed 0.45 m from v2 (turned to keep v3 in view), which with two 0.23 m hulls
    and the 0.1 m clearance need 0.56 m; "pair hulls overlapping": v1 and v2 of the block 0.3 m apart with 0.2 m hulls (a pair may touch,
    not overlap)."""
    base, change, key, words = REFUSED[case]
    with pytest.raises(ScenarioError) as info:
        docking_scenario_from_dict(_edit(base, change), file="t.yaml")
    assert info.value.key == key, info.value.message
    assert words in info.value.message


def test_clearance_refusal_names_distance_and_limit() -> None:
    """The message gives the centre distance and the least distance r_a + r_b + clearance = 0.56 m."""
    doc = _edit(
        LINE, lambda d: d["vehicles"]["v4"].__setitem__("initial", {"position": [2.0, -1.05], "yaw_deg": 139})
    )
    with pytest.raises(ScenarioError) as info:
        docking_scenario_from_dict(doc)
    assert "0.450 m apart" in info.value.message and "0.560 m" in info.value.message
