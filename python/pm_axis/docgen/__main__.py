"""``python -m pm_axis.docgen``."""

from . import main

raise SystemExit(main())
