"""`RigData`: one recorded experiment of the test rig, its CSV format and its checks.

CSV format: optional metadata lines ``# key: value`` (``name``, ``purpose``, ``muscle``), then one header
line of column names and one row per sample, SI units, absolute pressures in Pa:

======== ====== ============================================================================
column   unit   meaning
======== ====== ============================================================================
t        s      sample time, strictly increasing (1 kHz on the virtual rig)
x        m      measured carriage position x_S (0 where the right muscle is fully contracted)
v        m/s    measured carriage velocity (optional: derived from x when absent)
p_l, p_r Pa     measured absolute muscle pressures
s_l, s_r 1      valve commands in [-1, 1], each applied from its sample to the next
force    N      load-cell reading: the tension of the muscle under test (force and hysteresis tests)
x_held   m      position the bench holds or moves the carriage to (bench and held tests only)
======== ====== ============================================================================

``purpose`` names the fit the experiment serves: ``force_map``, ``volume_map``, ``valve``, ``friction``,
``mass`` or ``hysteresis`` (contraction reversals of a filled muscle on the force bench, `fit_hysteresis`),
or ``closed_loop`` for any other run of the closed loop on a free carriage (what the fit from motion alone,
`fit_force_difference`, reads besides the friction and mass runs; a recording of a run without a program's
purpose is one); ``muscle`` (``l`` or ``r``) the muscle a force or hysteresis test loads.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInput

__all__ = ["RigData", "COLUMNS", "REQUIRED", "OPTIONAL", "PURPOSES", "LOAD_CELL_PURPOSES", "write_table", "read_table"]

COLUMNS: dict[str, str] = {
    "t": "s",
    "x": "m",
    "v": "m/s",
    "p_l": "Pa",
    "p_r": "Pa",
    "s_l": "1",
    "s_r": "1",
    "force": "N",
    "x_held": "m",
}
REQUIRED = ("t", "x", "p_l", "p_r", "s_l", "s_r")
OPTIONAL = ("v", "force", "x_held")
PURPOSES = ("force_map", "volume_map", "valve", "friction", "mass", "closed_loop", "hysteresis")
#: The purposes whose experiments read a load cell (column ``force``) on the muscle ``muscle``.
LOAD_CELL_PURPOSES = ("force_map", "hysteresis")

# Plausible ranges of each channel in SI units; a value outside says "wrong unit" (bar, mm, kN, ms).
_RANGES: dict[str, tuple[float, float, str]] = {
    "x": (-0.05, 0.5, "m (millimetres? divide by 1000)"),
    "v": (-5.0, 5.0, "m/s (mm/s? divide by 1000)"),
    "p_l": (2e4, 2e6, "Pa absolute (bar? multiply by 1e5; gauge? add 1e5)"),
    "p_r": (2e4, 2e6, "Pa absolute (bar? multiply by 1e5; gauge? add 1e5)"),
    "s_l": (-1.0, 1.0, "normalised spool position in [-1, 1] (percent? divide by 100)"),
    "s_r": (-1.0, 1.0, "normalised spool position in [-1, 1] (percent? divide by 100)"),
    "force": (-2e4, 2e4, "N (mN? divide by 1000)"),
    "x_held": (-0.05, 0.5, "m (millimetres? divide by 1000)"),
}


@dataclass
class RigData:
    """One recorded experiment: the channels a real rig records (see the module doc for the columns)."""

    name: str
    purpose: str
    t: NDArray[np.float64]
    x: NDArray[np.float64]
    p_l: NDArray[np.float64]
    p_r: NDArray[np.float64]
    s_l: NDArray[np.float64]
    s_r: NDArray[np.float64]
    v: NDArray[np.float64] | None = None
    force: NDArray[np.float64] | None = None
    x_held: NDArray[np.float64] | None = None
    muscle: str | None = None
    meta: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = f"experiment {self.name!r}"
        if self.purpose not in PURPOSES:
            raise InvalidInput(f"{where}: purpose must be one of {', '.join(PURPOSES)}, got {self.purpose!r}")
        if self.muscle not in (None, "l", "r"):
            raise InvalidInput(f"{where}: muscle must be 'l' or 'r', got {self.muscle!r}")
        n = None
        for col in COLUMNS:
            a = getattr(self, col)
            if a is None:
                continue
            a = _column(a, f"{where}: column {col}")
            setattr(self, col, a)
            if n is None:
                n = len(a)
            elif len(a) != n:
                raise InvalidInput(f"{where}: column {col} has {len(a)} samples, column t has {n}")
        t = self.t
        if len(t) < 2:
            raise InvalidInput(f"{where}: column t: needs at least 2 samples, got {len(t)}")
        dt = np.diff(t)
        if not np.all(dt > 0):
            k = int(np.flatnonzero(dt <= 0)[0]) + 1
            raise InvalidInput(
                f"{where}: column t: time must be strictly increasing (row {k}: {t[k]} after {t[k - 1]})"
            )
        if float(np.median(dt)) > 0.5:
            raise InvalidInput(
                f"{where}: column t: median sample interval {np.median(dt):g} s; time must be in seconds "
                "(milliseconds? divide by 1000)"
            )
        for col, (lo, hi, unit) in _RANGES.items():
            a = getattr(self, col)
            if a is None:
                continue
            bad = np.flatnonzero((a < lo) | (a > hi))
            if bad.size:
                k = int(bad[0])
                raise InvalidInput(
                    f"{where}: column {col}: value {a[k]:g} at row {k} is outside {lo:g}..{hi:g}; units must be {unit}"
                )
        if self.purpose in LOAD_CELL_PURPOSES:
            test = "force test" if self.purpose == "force_map" else "hysteresis test"
            if self.force is None:
                raise InvalidInput(f"{where}: column force: missing (a {test} needs the load-cell reading)")
            if self.muscle is None:
                raise InvalidInput(f"{where}: muscle: missing (a {test} names the muscle it loads, l or r)")

    # -- conversions -----------------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.t)

    @property
    def columns(self) -> list[str]:
        """The columns this experiment holds, in the CSV order."""
        return [c for c in COLUMNS if getattr(self, c) is not None]

    def arrays(self) -> dict[str, NDArray[np.float64]]:
        """The columns as numpy arrays (copies), keyed by column name."""
        return {c: np.array(getattr(self, c)) for c in self.columns}

    @classmethod
    def from_arrays(
        cls,
        name: str,
        purpose: str,
        arrays: Mapping[str, ArrayLike],
        muscle: str | None = None,
        meta: Mapping[str, str] | None = None,
    ) -> RigData:
        """An experiment from a mapping of column name to array; raises `InvalidInput` naming the column."""
        where = f"experiment {name!r}"
        unknown = [k for k in arrays if k not in COLUMNS]
        if unknown:
            raise InvalidInput(f"{where}: column {unknown[0]}: unknown (known: {', '.join(COLUMNS)})")
        for c in REQUIRED:
            if c not in arrays:
                raise InvalidInput(f"{where}: column {c}: missing")
        cols = {c: np.asarray(arrays[c], dtype=np.float64) for c in arrays}
        return cls(name=name, purpose=purpose, muscle=muscle, meta=dict(meta or {}), **cols)

    def velocity(self) -> NDArray[np.float64]:
        """The measured velocity, or the derivative of the measured position where none was recorded."""
        if self.v is not None:
            return self.v
        return np.gradient(self.x, self.t)

    # -- CSV -------------------------------------------------------------------------------------------

    def to_csv(self, path: str | Path) -> None:
        """Write the experiment as CSV (metadata lines, header, one row per sample)."""
        meta = {"name": self.name, "purpose": self.purpose, **self.meta}
        if self.muscle is not None:
            meta["muscle"] = self.muscle
        write_table(path, meta, self.arrays())

    @classmethod
    def from_csv(cls, path: str | Path, purpose: str | None = None, name: str | None = None) -> RigData:
        """Read an experiment written by `to_csv` (or by a rig in the same format).

        ``purpose`` and ``name`` override the metadata lines; without either, the name is the file stem.
        """
        p = Path(path)
        meta, cols = read_table(p)
        purpose = purpose or meta.pop("purpose", None)
        nm = name or meta.pop("name", None) or p.stem
        meta.pop("name", None)
        if purpose is None:
            raise InvalidInput(f"{p}: purpose: missing (a '# purpose: ...' line or the purpose argument)")
        muscle = meta.pop("muscle", None)
        return cls.from_arrays(nm, purpose, cols, muscle=muscle, meta=meta)


def _column(a: ArrayLike, where: str) -> NDArray[np.float64]:
    try:
        v = np.ascontiguousarray(a, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{where}: must be numbers ({e})") from None
    if v.ndim != 1:
        raise InvalidInput(f"{where}: must be one-dimensional, got shape {v.shape}")
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        raise InvalidInput(f"{where}: {v[bad[0]]} at row {int(bad[0])} (every value must be a finite number)")
    return v


def write_table(path: str | Path, meta: Mapping[str, str], cols: Mapping[str, NDArray[np.float64]]) -> None:
    """CSV with ``# key: value`` metadata lines, a header and full-precision rows."""
    names = list(cols)
    data = np.column_stack([cols[c] for c in names])
    head = "".join(f"# {k}: {v}\n" for k, v in meta.items())
    with Path(path).open("w", encoding="utf-8") as f:
        f.write(head)
        f.write(",".join(names) + "\n")
        np.savetxt(f, data, delimiter=",", fmt="%.10g")


def read_table(path: Path) -> tuple[dict[str, str], dict[str, NDArray[np.float64]]]:
    """Read `write_table`'s format; raises `InvalidInput` naming the file and the column."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as e:
        raise InvalidInput(f"{path}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise InvalidInput(f"{path}: not UTF-8 text (byte {e.start}); a CSV table of numbers is expected") from None
    meta: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].startswith("#"):
        k, _, v = lines[i][1:].partition(":")
        meta[k.strip()] = v.strip()
        i += 1
    if i >= len(lines):
        raise InvalidInput(f"{path}: no header line of column names")
    names = [c.strip() for c in lines[i].split(",")]
    rows = [ln for ln in lines[i + 1 :] if ln.strip()]
    data = np.full((len(rows), len(names)), np.nan)
    for r, ln in enumerate(rows):
        fields = ln.split(",")
        if len(fields) != len(names):
            raise InvalidInput(f"{path}: row {r}: {len(fields)} fields, the header has {len(names)}")
        for c, s in enumerate(fields):
            try:
                data[r, c] = float(s)
            except ValueError:
                raise InvalidInput(f"{path}: column {names[c]}: {s.strip()!r} at row {r} is not a number") from None
    return meta, {c: data[:, j] for j, c in enumerate(names)}
