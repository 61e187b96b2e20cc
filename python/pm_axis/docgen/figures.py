"""The figures of the README and ``docs/``, each drawn by its function with the JSON file of the numbers it
shows."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

# ---- figures -------------------------------------------------------------------------------------------

#: docs/ figure -> what it shows. Each is drawn by `figures` with a JSON file of the numbers it shows beside
#: it (``fig4_rig.png`` -> ``fig4_rig.json``), which the docs test compares with a fresh computation.
FIGURES: dict[str, str] = {
    "fig4_rig.png": "Fig. 4 on `rig`: references and tracking errors (`pm-axis reproduce --out`)",
    "fig5_observer.png": "Fig. 5: the position error with and without the observer (`pm-axis reproduce --out`)",
    "robustness.png": "max |e_x| over the robustness grid (`pm-axis robustness --out`)",
}


def figure_json(png: str) -> str:
    """The numbers file of the figure ``png``."""
    return png.removesuffix(".png") + ".json"


def figures() -> dict[str, tuple[dict[str, Any], Callable[[Path], Any]]]:
    """Every figure of `FIGURES`: the numbers it shows and a function drawing it at a path; one run of
    `pm_axis.analysis.reproduce` and of the robustness campaign."""
    from .. import plots
    from .. import robustness as rb
    from ..analysis import reproduce

    res = reproduce(progress=None)
    rob = rb.robustness(progress=False)
    on, off = res["rig"], res["rig_no_observer"]
    out: dict[str, tuple[dict[str, Any], Callable[[Path], Any]]] = {
        "fig4_rig.png": (plots.fig4_numbers(on), lambda p: plots.fig4(on, p)),
        "fig5_observer.png": (plots.fig5_numbers(on, off), lambda p: plots.fig5(on, off, p)),
        "robustness.png": (rb.figure_numbers(rob), lambda p: rb.figure(rob, p)),
    }
    assert list(out) == list(FIGURES)
    return out


def _numbers_text(png: str, numbers: dict[str, Any]) -> str:
    doc = {"generated": f"by `python -m pm_axis.docgen`: the numbers docs/{png} shows", "shows": numbers}
    return json.dumps(doc, indent=2, ensure_ascii=False) + "\n"
