"""The dataset CSV format: load, validate, write.

One row per sample, a header line naming the columns (any order):

=========== ===============================================================
p1_pa..pN_pa absolute chamber pressures, Pa, chambers 1..N (serial fields 0..N-1)
p_atm_pa     atmospheric / tare pressure for that sample, Pa
phi_deg      true yaw, degrees in [0, 360) (tool frame, toward the plate)
delta_mm     lateral offset = exposed lip length, mm (>= 0)
=========== ===============================================================

The chamber count N (3..8, :mod:`smartcup.chambers`) is the number of pressure columns:
every header cell of the form ``p<k>_pa`` is one, and they must be ``p1_pa`` to ``pN_pa``
without a gap (a header with ``p1_pa,p2_pa,p4_pa`` is an error naming the missing
``p3_pa``). A 4-chamber file (the paper's cup) is read and written exactly as before the
chamber count became a property of the data; the writer writes ``p1_pa..pN_pa`` for the
N columns of the pressures, then the columns below in the same order.

The file may be UTF-8 with or without a BOM, with LF or CRLF line ends, with
spaces around cells (a spreadsheet's CSV export loads as is: unnamed padding
columns, trailing separators and rows of empty cells are skipped). Cells are plain
decimal numbers (``1e5`` is fine; ``1_0`` or non-ASCII digits are not numbers).
Extra columns are allowed and ignored, except ``pose_id`` (a pose label, used by
``--split pose`` and written by ``smartcup simulate``: integers are kept as they are;
any other labels, e.g. ``plate3_pose12``, are numbered 0, 1, ... in order of first
appearance), and ``cup_id`` (which cup a row comes from, used by ``--split cup`` and
written by ``smartcup simulate --cups N`` and ``smartcup record``; numbered like
``pose_id``). For
``smartcup predict`` the columns ``phi_deg`` and ``delta_mm`` are optional (absent, or
present with empty cells).

Validation (each a one-line :class:`~smartcup.errors.DatasetError` naming the file,
the row and the column): missing columns, wrong number of cells, non-numeric
cells, NaN/inf, pressures (p1..pN and p_atm) outside the sensor's 0..172,369 Pa
range, angles outside [0, 360), negative offsets, an empty file or one with no
data rows. Rows are counted 1-based over data rows (the header is not a row), so
"row 7" is line 8 of the file; messages give both.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN, check_n_chambers
from smartcup.errors import DatasetError, read_input_file
from smartcup.model.modelfile import atomic_write_bytes
from smartcup.sensors import FULL_SCALE_PA

PRESSURE_COLUMNS = ("p1_pa", "p2_pa", "p3_pa", "p4_pa")
"""The pressure columns of a 4-chamber file (:func:`pressure_columns` for any n)."""
ATM_COLUMN = "p_atm_pa"
PHI_COLUMN = "phi_deg"
DELTA_COLUMN = "delta_mm"
POSE_COLUMN = "pose_id"
CUP_COLUMN = "cup_id"
COLUMNS = (*PRESSURE_COLUMNS, ATM_COLUMN, PHI_COLUMN, DELTA_COLUMN)
P_MIN_PA = 0.0
#: The MPRLS full scale (25 psi = 172,368.93 Pa) rounded up to the whole pascal, so a log
#: that writes whole pascals still holds a full-scale reading.
P_MAX_PA = float(math.ceil(FULL_SCALE_PA))
# A plain decimal number (what spreadsheets and loggers write). Python's float() also
# takes '1_0' (= 10) and non-ASCII digits; those are rejected as non-numeric.
_NUMBER_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_PRESSURE_RE = re.compile(r"p(\d+)_pa", re.ASCII)
_NONFINITE = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"}


@dataclass
class Dataset:
    """Samples as numpy arrays; ``phi_deg``/``delta_mm``/``pose_id`` may be None."""

    p: NDArray[np.float64]  # (N, n chambers) absolute chamber pressures, Pa
    p_atm: NDArray[np.float64]  # (N,)
    phi_deg: NDArray[np.float64] | None = None
    delta_mm: NDArray[np.float64] | None = None
    pose_id: NDArray[np.int64] | None = None
    name: str = "<memory>"
    sha256: str = ""
    cup_id: NDArray[np.int64] | None = None

    def __len__(self) -> int:
        return int(self.p.shape[0])

    @property
    def n_chambers(self) -> int:
        """The number of chambers (pressure columns)."""
        return int(self.p.shape[1])

    @property
    def gauge_pa(self) -> NDArray[np.float64]:
        """Gauge pressures p_i - p_atm (N, n chambers), Pa; negative under vacuum."""
        return self.p - self.p_atm[:, None]

    def subset(self, idx: ArrayLike) -> Dataset:
        i = np.asarray(idx)
        return Dataset(
            p=self.p[i],
            p_atm=self.p_atm[i],
            phi_deg=None if self.phi_deg is None else self.phi_deg[i],
            delta_mm=None if self.delta_mm is None else self.delta_mm[i],
            pose_id=None if self.pose_id is None else self.pose_id[i],
            name=self.name,
            sha256=self.sha256,
            cup_id=None if self.cup_id is None else self.cup_id[i],
        )


def pressure_columns(n: int) -> tuple[str, ...]:
    """The pressure columns of an n-chamber file: ``p1_pa`` .. ``p<n>_pa``."""
    return tuple(f"p{k}_pa" for k in range(1, check_n_chambers(n) + 1))


def _header_pressure_columns(name: str, header: list[str]) -> tuple[str, ...]:
    """The file's pressure columns (``p<k>_pa`` cells of the header), checked to be
    ``p1_pa..pN_pa`` with N in 3..8; none at all: the 4 of the paper's file (the missing-
    column check then names them)."""
    found: dict[int, str] = {}
    for h in header:
        m = _PRESSURE_RE.fullmatch(h)
        if m is None:
            continue
        k = int(m.group(1))
        if h != f"p{k}_pa" or k < 1:
            raise DatasetError(f"{name}: header: pressure column {h!r}: chambers are "
                               f"numbered p1_pa, p2_pa, ... (no zero, no leading zeros)")
        found[k] = h
    if not found:
        return PRESSURE_COLUMNS
    n = max(found)
    gaps = [f"p{k}_pa" for k in range(1, n + 1) if k not in found]
    have = ", ".join(found[k] for k in sorted(found))
    if gaps:
        raise DatasetError(f"{name}: header: pressure columns {have} are not p1_pa..p{n}_pa: "
                           f"missing {', '.join(gaps)}")
    if not N_CHAMBERS_MIN <= n <= N_CHAMBERS_MAX:
        raise DatasetError(f"{name}: header: {n} pressure column{'s' if n > 1 else ''} "
                           f"({have}); a cup has {N_CHAMBERS_MIN}..{N_CHAMBERS_MAX} chambers")
    return tuple(found[k] for k in range(1, n + 1))


def _where(path: str, row: int, col: str, line: int | None = None) -> str:
    ln = row + 1 if line is None else line
    return f"{path}: row {row} (data row, 1-based; line {ln}), column {col}"


def load_dataset(path: str | os.PathLike[str], require_labels: bool = True) -> Dataset:
    """Read and validate a dataset CSV. ``require_labels``: phi_deg and delta_mm needed."""
    p = str(path)
    return parse_dataset(read_input_file(p, "dataset file", DatasetError), p, require_labels)


def parse_dataset(raw: bytes, name: str, require_labels: bool = True) -> Dataset:
    sha = hashlib.sha256(raw).hexdigest()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DatasetError(f"{name}: not UTF-8 text (byte {exc.start})") from None
    if not text.strip():
        raise DatasetError(f"{name}: empty file (expected a header line with {','.join(COLUMNS)})")
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader)
    except csv.Error as exc:
        raise DatasetError(f"{name}: line 1 (header): {exc}") from None
    header = [h.strip() for h in header]
    pcols = _header_pressure_columns(name, header)
    columns = (*pcols, ATM_COLUMN, PHI_COLUMN, DELTA_COLUMN)
    known = {*columns, POSE_COLUMN, CUP_COLUMN}
    seen: set[str] = set()
    for h in header:
        # Unnamed or repeated extra columns (a spreadsheet's padding ",,") are ignored;
        # a repeated column that is read would be ambiguous.
        if h in seen and h in known:
            raise DatasetError(f"{name}: header: duplicate column {h!r}")
        seen.add(h)
    required = list(columns) if require_labels else [*pcols, ATM_COLUMN]
    missing = [c for c in required if c not in seen]
    if missing:
        raise DatasetError(
            f"{name}: header: missing column{'s' if len(missing) > 1 else ''} "
            f"{', '.join(missing)} (have: {', '.join(header)})"
        )
    wanted = [c for c in columns if c in seen]
    index = {c: header.index(c) for c in wanted}
    pose_index = header.index(POSE_COLUMN) if POSE_COLUMN in seen else None
    cup_index = header.index(CUP_COLUMN) if CUP_COLUMN in seen else None
    ncol = len(header)
    values: dict[str, list[float]] = {c: [] for c in wanted}
    pose_cells: list[str] = []
    cup_cells: list[str] = []
    # Without require_labels (predict, verify) phi_deg/delta_mm may be present but left
    # empty (a template with blank label cells); such a column is dropped, not an error.
    optional = set() if require_labels else {PHI_COLUMN, DELTA_COLUMN}
    unlabelled: set[str] = set()
    row = 0
    try:
        for cells in reader:
            if all(not c.strip() for c in cells):
                continue  # blank line, or an empty row of separators (",,,,")
            row += 1
            if len(cells) > ncol and all(not c.strip() for c in cells[ncol:]):
                cells = cells[:ncol]  # trailing empty cells (a trailing separator)
            if len(cells) < ncol:
                col = header[len(cells)] or f"#{len(cells) + 1}"
                raise DatasetError(
                    f"{_where(name, row, col, reader.line_num)}: missing cell "
                    f"({len(cells)} cells, header has {ncol})"
                )
            if len(cells) != ncol:
                raise DatasetError(
                    f"{name}: row {row} (data row, 1-based; line {reader.line_num}): "
                    f"{len(cells)} cells, header has {ncol}"
                )
            for c in wanted:
                cell = cells[index[c]].strip()
                if not cell and c in optional:
                    unlabelled.add(c)  # an empty optional label: the column is dropped
                    values[c].append(math.nan)
                    continue
                if _NUMBER_RE.fullmatch(cell):
                    v = float(cell)
                elif cell.lower() in _NONFINITE:
                    v = math.nan
                else:
                    raise DatasetError(
                        f"{_where(name, row, c, reader.line_num)}: not a number: {cell[:40]!r}"
                    )
                if not math.isfinite(v):
                    raise DatasetError(
                        f"{_where(name, row, c, reader.line_num)}: {cell!r} is not finite"
                    )
                _check_range(name, row, reader.line_num, c, v, c in pcols)
                values[c].append(v)
            if pose_index is not None:
                pose_cells.append(cells[pose_index].strip())
            if cup_index is not None:
                cup_cells.append(cells[cup_index].strip())
    except csv.Error as exc:
        raise DatasetError(f"{name}: line {reader.line_num}: malformed CSV: {exc}") from None
    if row == 0:
        raise DatasetError(f"{name}: no data rows after the header")
    p = np.column_stack([np.asarray(values[c], dtype=np.float64) for c in pcols])
    pose = None if pose_index is None else _pose_labels(pose_cells)
    cup = None if cup_index is None else _pose_labels(cup_cells)
    for c in unlabelled:
        del values[c]
    return Dataset(
        p=p,
        p_atm=np.asarray(values[ATM_COLUMN], dtype=np.float64),
        phi_deg=np.asarray(values[PHI_COLUMN], dtype=np.float64) if PHI_COLUMN in values else None,
        delta_mm=(
            np.asarray(values[DELTA_COLUMN], dtype=np.float64) if DELTA_COLUMN in values else None
        ),
        pose_id=pose,
        name=name,
        sha256=sha,
        cup_id=cup,
    )


_INT_RE = re.compile(r"[+-]?\d+(?:\.0*)?", re.ASCII)


def _pose_labels(cells: list[str]) -> NDArray[np.int64]:
    """pose_id cells -> int64: integers as written, else labels numbered by first use."""
    if all(_INT_RE.fullmatch(c) and abs(float(c)) < 2**62 for c in cells):
        return np.array([int(float(c)) for c in cells], dtype=np.int64)
    ids: dict[str, int] = {}
    return np.array([ids.setdefault(c, len(ids)) for c in cells], dtype=np.int64)


def _check_range(name: str, row: int, line: int, col: str, v: float,
                 pressure: bool = False) -> None:
    if pressure or col == ATM_COLUMN:
        if not P_MIN_PA <= v <= P_MAX_PA:
            where = _where(name, row, col, line)
            raise DatasetError(f"{where}: pressure {v:g} Pa outside the sensor range "
                               f"0..{P_MAX_PA:g} Pa")
    elif col == PHI_COLUMN:
        if not 0.0 <= v < 360.0:
            where = _where(name, row, col, line)
            raise DatasetError(f"{where}: angle {v:g} deg outside [0, 360)")
    elif col == DELTA_COLUMN and v < 0.0:
        where = _where(name, row, col, line)
        raise DatasetError(f"{where}: offset {v:g} mm is negative")


def _fmt(v: float, decimals: int | None) -> str:
    if decimals is None:
        return repr(float(v)) if v != int(v) else str(int(v))
    return f"{v:.{decimals}f}"


def dataset_to_csv_bytes(ds: Dataset, extra: Mapping[str, ArrayLike] | None = None) -> bytes:
    """CSV text of a dataset: pressures with 2 decimals (like the lab firmware), one
    column per chamber (``p1_pa..pN_pa``)."""
    if ds.p.ndim != 2:
        raise ValueError(f"pressures must have shape (N, chambers), got {ds.p.shape}")
    cols: list[tuple[str, NDArray, int | None]] = [
        (c, ds.p[:, k], 2) for k, c in enumerate(pressure_columns(ds.p.shape[1]))
    ]
    cols.append((ATM_COLUMN, ds.p_atm, 2))
    if ds.phi_deg is not None:
        cols.append((PHI_COLUMN, ds.phi_deg, None))
    if ds.delta_mm is not None:
        cols.append((DELTA_COLUMN, ds.delta_mm, None))
    if ds.pose_id is not None:
        cols.append((POSE_COLUMN, ds.pose_id, None))
    if ds.cup_id is not None:
        cols.append((CUP_COLUMN, ds.cup_id, None))
    for k, v in (extra or {}).items():
        cols.append((k, np.asarray(v), None))
    out = io.StringIO()
    out.write(",".join(c for c, _, _ in cols) + "\n")
    n = len(ds)
    str_cols = []
    for _, arr, dec in cols:
        if dec is not None:
            str_cols.append([f"{x:.{dec}f}" for x in np.asarray(arr, dtype=np.float64)])
        elif np.issubdtype(np.asarray(arr).dtype, np.integer):
            str_cols.append([str(int(x)) for x in arr])
        else:
            str_cols.append([_fmt(float(x), None) for x in arr])
    for i in range(n):
        out.write(",".join(c[i] for c in str_cols) + "\n")
    return out.getvalue().encode()


def write_dataset(
    path: str | os.PathLike[str], ds: Dataset, extra: Mapping[str, ArrayLike] | None = None
) -> str:
    """Write ``ds`` atomically (temp file + rename); returns the file's SHA-256."""
    data = dataset_to_csv_bytes(ds, extra)
    atomic_write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


def load_data(path: str | os.PathLike[str], require_labels: bool = True) -> Dataset:
    """A dataset CSV, or the lab's MATLAB logs (a ``.mat`` file or a directory of them)."""
    p = Path(path)
    if p.suffix.lower() == ".mat" or p.is_dir():
        from smartcup.dataset.matlab import load_mat_logs, mat_files

        return load_mat_logs(mat_files(p))
    return load_dataset(path, require_labels)
