"""The Foxglove layout that ships with pm-axis (docs/foxglove/pm_axis_layout.json, docs/runner.md): every plotted
path is a field of a recording's topic (or of the layout's own tracking-error script), every panel of the tree is
configured and every configured panel is placed, and the script reads topics that exist. A renamed field fails
here before a user sees an empty plot."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from pm_axis import recording

LAYOUT = Path(__file__).resolve().parents[1] / "docs" / "foxglove" / "pm_axis_layout.json"


def _leaves(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def test_every_plotted_path_is_a_recorded_field_and_every_panel_is_placed() -> None:
    layout = json.loads(LAYOUT.read_text())
    fields = {t[0]: {f[0] for f in t[3]} for t in recording.TOPICS}
    (script,) = layout["userNodes"].values()
    src = script["sourceCode"]
    out_topic = re.search(r'export const output = "([^"]+)"', src)
    inputs = re.search(r"export const inputs = \[([^\]]*)\]", src)
    assert out_topic and inputs
    assert all(t in fields for t in re.findall(r'"([^"]+)"', inputs.group(1)))
    fields[out_topic.group(1)] = set(re.findall(r"(\w+): number", src.split("type Output =", 1)[1].split(";\n", 1)[0]))
    assert fields[out_topic.group(1)] == {"t", "e_x_mm"}
    plotted = set()
    for panel, cfg in layout["configById"].items():
        assert panel.startswith("Plot!") and cfg["foxglovePanelTitle"]
        for p in cfg["paths"]:
            topic, field = p["value"].rsplit(".", 1)
            assert field in fields[topic], p["value"]
            plotted.add(topic)
    assert set(_leaves(layout["layout"])) == set(layout["configById"])
    # What people look at: position and reference, the error, both pressures and their references, the
    # spool commands, the supervisor's level, the loop's lateness.
    for t in ("measurement", "reference", "controller", "command", "supervisor", "timing"):
        assert f"/pm_axis/{t}" in plotted, t
