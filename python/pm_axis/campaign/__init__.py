"""Campaigns: many closed-loop runs of one base scenario, over a full grid of scenario keys, Monte Carlo
samples of them, or both (each grid point gets the ``n`` samples).

A key is named by its dotted path (``plant.mass``, ``plant.valve.sonic_conductance``, see
``docs/schema.md``). A grid value is a value of the key, or ``"x0.5"``: the base value times 0.5. A
sample is drawn from ``{"uniform": [lo, hi]}``, ``{"normal": [mean, sd]}``, ``{"log_uniform": [lo, hi]}``,
``{"choice": [a, b, ...]}``, or scales the base value: ``"x0.7..1.3"`` (a factor uniform in [0.7, 1.3]) or
``{"scale": <any numeric distribution>}``. Scaling a table key (``plant.friction``) scales every float
member of it (integer members such as ``plant.hysteresis.elements`` are counts and stay); a table that is
``false`` (off) stays off, since a zero force scaled is zero. A scaled integer key is rounded. The column
of a scaled key holds the factor and is named for it: ``"plant.friction factor"`` (`factor_column`); a
grid key takes factors or values, not both.

Run ``i``'s scenario depends only on the campaign (base, grid, samples, ``n``, ``seed``) and ``i``: its
samples come from a generator seeded with ``(seed, i)``, and so does ``sensors.seed`` unless the campaign
varies that key itself (``grid = {"sensors.seed": [0]}`` holds it fixed). So the table is the same
whatever runs it: serially, on threads, on processes or on a Dask cluster.

`run` executes a campaign (the runs travel as scenario dicts and return their metrics) and returns a
`CampaignResult` whose ``table`` is a pandas DataFrame (``pip install 'pm-axis[campaign]'``).
"""

from __future__ import annotations

# The package is split by what it holds: `keys` (the varied keys and their values), `spec` (`Campaign`),
# `result` (`CampaignResult`) and `execute` (`run`); the names below are its interface (``X as X``: offered
# here beside `__all__`, which the API reference lists).
from .execute import STATUSES as STATUSES
from .execute import CampaignInterrupted, run, run_one
from .keys import factor_column as factor_column
from .result import TIMING_COLUMNS as TIMING_COLUMNS
from .result import CampaignResult
from .result import worst_of as worst_of
from .result import worst_table as worst_table
from .spec import Campaign
from .spec import Job as Job

__all__ = ["Campaign", "CampaignInterrupted", "CampaignResult", "run", "run_one"]
