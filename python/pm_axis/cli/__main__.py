"""``python -m pm_axis.cli``: the ``pm-axis`` console script."""

from . import main

raise SystemExit(main())
