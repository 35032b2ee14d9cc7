"""Profiles a user gives as CSV files: the foundation's stiffness k(x) and the
rail top's unevenness r(s).

A stiffness profile file has the columns x [m] (any chainage, strictly
increasing) and k [N/m^2] (> 0): the foundation stiffness, piecewise linear
between the samples and constant beyond the first and last (the homogeneous
sides), and optionally zeta [-] in (0, 0.95], the damping ratio per sample
(c = 2 zeta sqrt(rho k); without it the track's zeta). The run places it with
the start of its first change at x_tc.

A rail profile file has a header row naming its columns and one sample per row:

    # a settlement trough before the abutment (lines starting with # are comments)
    s,r
    -12.0,0.0
    -8.0,-0.004
    -4.0,0.0

s [m] the position from the transition centre (negative: before it), strictly
increasing; r [m] the rail top's elevation at rest, positive upward (a settlement
is negative), |r| <= 0.1 m. Linear between the samples, constant beyond the first
and last. Further columns are ignored. Every error names the file, and where it
applies the row (counted as a text editor counts lines) and the column.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from solver.params import (
    RAIL_MAX,
    PROFILE_MAX_POINTS,
    ParameterError,
    RailGeometry,
    Transition,
)

from .userfiles import UserFileError, read_text

MAX_FILE_BYTES = 50_000_000


class ProfileFileError(UserFileError):
    """A profile file that cannot be used; the message names the file (and row)."""


def file_text(path, what: str) -> str:
    """The text of a profile file (ProfileFileError naming it if unreadable,
    too large or not UTF-8)."""
    path = Path(path)
    where = f"{what} file {str(path)!r}"
    try:
        return read_text(
            path, where, MAX_FILE_BYTES, "a profile file", encoding="utf-8-sig"
        )
    except UserFileError as exc:
        raise ProfileFileError(str(exc)) from None


def upload_text(data: bytes, name: str, what: str) -> str:
    """The text of an uploaded profile (the dashboard's), checked as a file is."""
    where = f"{what} file {name!r}"
    if len(data) > MAX_FILE_BYTES:
        raise ProfileFileError(
            f"{where} is {len(data)} bytes; a profile file is at most "
            f"{MAX_FILE_BYTES} bytes"
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ProfileFileError(f"cannot read {where}: {exc}") from None


def read_columns(
    text: str, names: tuple[str, ...], where: str, optional: tuple[str, ...] = ()
) -> dict:
    """{name: float array} of the columns `names` (and of those of `optional`
    the header has) of CSV text with a header row (names matched without regard
    to case or surrounding spaces; '#' lines are comments), and '_lines' the
    rows' line numbers. ProfileFileError naming `where` (the file), the row and
    the column for a missing column, a non-number or a non-finite value."""
    rows = [
        (i, row)
        for i, row in enumerate(csv.reader(text.splitlines()), start=1)
        if row and not row[0].lstrip().startswith("#") and any(c.strip() for c in row)
    ]
    if not rows:
        raise ProfileFileError(
            f"{where} is empty: it needs a header row {','.join(names)}"
        )
    line, header = rows[0]
    found = [c.strip().lower() for c in header]
    index = {}
    for name in names:
        if name not in found:
            raise ProfileFileError(
                f"{where}, row {line}: no column {name!r} in the header "
                f"{','.join(c.strip() for c in header)!r}; the columns are "
                f"{', '.join(names)}"
            )
        index[name] = found.index(name)
    for name in optional:
        if name in found:
            index[name] = found.index(name)
    data = rows[1:]
    if len(data) > PROFILE_MAX_POINTS:
        raise ProfileFileError(
            f"{where} has {len(data)} rows; at most {PROFILE_MAX_POINTS}"
        )
    out = {name: np.empty(len(data)) for name in index}
    for k, (line, row) in enumerate(data):
        for name, col in index.items():
            cell = row[col].strip() if col < len(row) else ""
            try:
                val = float(cell)
            except ValueError:
                raise ProfileFileError(
                    f"{where}, row {line}, column {name!r}: expected a number, "
                    f"got {cell!r}"
                ) from None
            if not math.isfinite(val):
                raise ProfileFileError(
                    f"{where}, row {line}, column {name!r}: {cell!r} is not finite"
                )
            out[name][k] = val
    out["_lines"] = np.array([line for line, _ in data])
    return out


RAIL = "rail profile"
STIFFNESS = "stiffness profile"


def load_rail_profile(path) -> tuple:
    """(s, r) samples [m] of a rail profile file, checked (module docstring):
    at least 2 rows, s strictly increasing, |r| <= RAIL_MAX; ProfileFileError
    naming the file, the row and the column otherwise."""
    return parse_rail_profile(file_text(path, RAIL), str(path))


def parse_rail_profile(text: str, name: str) -> tuple:
    """`load_rail_profile` of the text of a file called `name`."""
    where = f"{RAIL} file {name!r}"
    cols = read_columns(text, ("s", "r"), where)
    s, r, lines = cols["s"], cols["r"], cols["_lines"]
    _check_samples(where, s, lines, "s")
    big = np.flatnonzero(np.abs(r) > RAIL_MAX)
    if big.size:
        k = big[0]
        raise ProfileFileError(
            f"{where}, row {lines[k]}, column 'r': {r[k]:g} m is outside "
            f"[-{RAIL_MAX:g}, {RAIL_MAX:g}] m (r is in metres: 5 mm is 0.005)"
        )
    try:
        RailGeometry(rail_profile=(s, r))
    except ParameterError as exc:
        raise ProfileFileError(f"{where}: {exc}") from None
    return tuple(s), tuple(r)


def load_stiffness_profile(path) -> tuple:
    """(x [m], k [N/m^2]) samples of a stiffness profile file, or (x, k, zeta)
    when it has a zeta column (the damping ratio per sample), checked: at least
    2 rows, x strictly increasing, k > 0, zeta in (0, 0.95]; ProfileFileError
    naming the file, the row and the column otherwise."""
    return parse_stiffness_profile(file_text(path, STIFFNESS), str(path))


def parse_stiffness_profile(text: str, name: str) -> tuple:
    """`load_stiffness_profile` of the text of a file called `name`."""
    where = f"{STIFFNESS} file {name!r}"
    cols = read_columns(text, ("x", "k"), where, optional=("zeta",))
    x, k, lines = cols["x"], cols["k"], cols["_lines"]
    _check_samples(where, x, lines, "x")
    bad = np.flatnonzero(k <= 0)
    if bad.size:
        i = bad[0]
        raise ProfileFileError(
            f"{where}, row {lines[i]}, column 'k': {k[i]:g} N/m^2 must be > 0 "
            "(a foundation stiffness)"
        )
    samples = (x, k)
    if "zeta" in cols:
        zeta = cols["zeta"]
        bad = np.flatnonzero((zeta <= 0) | (zeta > 0.95))
        if bad.size:
            i = bad[0]
            raise ProfileFileError(
                f"{where}, row {lines[i]}, column 'zeta': {zeta[i]:g} is outside "
                "(0, 0.95] (the foundation's damping ratio)"
            )
        samples = (x, k, zeta)
    try:
        Transition(profile=samples)
    except ParameterError as exc:
        raise ProfileFileError(f"{where}: {exc}") from None
    return tuple(tuple(a) for a in samples)


def _check_samples(where, x, lines, name) -> None:
    """At least 2 data rows and `name` strictly increasing (the row named)."""
    if x.size < 2:
        raise ProfileFileError(f"{where} has {x.size} data rows; it needs at least 2")
    bad = np.flatnonzero(np.diff(x) <= 0)
    if bad.size:
        i = bad[0] + 1
        raise ProfileFileError(
            f"{where}, row {lines[i]}, column {name!r}: {x[i]:g} m does not increase "
            f"on the row before ({x[i - 1]:g} m); {name} must be strictly increasing"
        )
