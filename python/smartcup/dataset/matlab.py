"""Loader for the lab's per-pose MATLAB logs (needs the optional extra ``matlab``: scipy).

One ``.mat`` file per pose; the pose is in the file name::

    <anything>_xoffset_<mm>_theta_<deg>.mat      e.g. plate_xoffset_7.5_theta_45.mat

(``<mm>`` and ``<deg>`` are decimal numbers; ``p`` may stand for the decimal point,
``7p5``; a leading ``-`` or ``m`` is a minus sign. The yaw is wrapped onto
[0, 360).)

Inside, the pressure topic is a struct (default variable name ``pressure``; else
the first struct with the two fields below) with:

* ``data``: an N x C numeric matrix, one row per sample;
* ``columns``: C column names (a cell array of strings, or a char matrix). The
  chamber pressures are found by name, case-insensitively: ``p1``..``pN`` (also
  ``p1_pa``, ``ch1``, ``chamber1``) are chambers 1..N; if a ``p0`` column exists the
  names are serial fields instead, ``p0``..``p<N-1>`` = chambers 1..N. The chamber
  count N (3..8) is the number of chambers found from chamber 1 on without a gap (a
  chamber column after a missing one is an error naming the missing chamber). Other
  columns (``time`` ...) are ignored.
* optional ``units``: ``'Pa'`` (default), ``'hPa'``, ``'kPa'`` or ``'psi'``: the unit of
  the pressure columns (absolute pressure).
* optional tare: a field ``p_atm`` (or ``tare``), scalar or one value per chamber (N),
  in the same unit; or a per-sample column named ``p_atm`` (also ``p_atm_pa``,
  ``patm``), the dataset CSV's convention (no samples dropped). Without either the
  tare is what the lab's host code does before
  every pose: the mean of the first ``tare_samples`` samples (pump off) of each
  chamber; those samples are then dropped from the data.

The dataset has one ``p_atm`` per row, so a per-chamber tare t_i is folded in:
``p_i' = p_i - t_i + mean(t)`` and ``p_atm = mean(t)``, which keeps the gauge
pressures ``p_i - t_i`` exact. Optionally the lab's ``moving_average`` (7 samples)
is applied to the gauge pressures (default 1 = off: logs that already hold averaged
values stay as they are).
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN
from smartcup.dataset.table import P_MAX_PA, Dataset
from smartcup.errors import DatasetError, SmartcupError

_NUM = r"([-m]?\d+(?:[.p]\d+)?)"
NAME_RE = re.compile(rf"_xoffset_{_NUM}_theta_{_NUM}\.mat$", re.IGNORECASE)
UNITS = {"pa": 1.0, "hpa": 100.0, "kpa": 1000.0, "psi": 6894.757}
ATM_COLUMNS = ("p_atm", "p_atm_pa", "patm")


def _scipy_io():
    try:
        import scipy.io
    except ImportError:
        raise SmartcupError(
            "reading MATLAB logs needs scipy: pip install 'smartcup[matlab]' (or pip install scipy)"
        ) from None
    return scipy.io


def _num(text: str) -> float:
    t = text.lower().replace("p", ".")
    if t.startswith("m"):
        t = "-" + t[1:]
    return float(t)


def parse_pose_name(path: str | os.PathLike[str]) -> tuple[float, float]:
    """(delta_mm, phi_deg in [0, 360)) from ``..._xoffset_<mm>_theta_<deg>.mat``."""
    name = Path(path).name
    m = NAME_RE.search(name)
    if not m:
        raise DatasetError(f"{path}: file name does not match '..._xoffset_<mm>_theta_<deg>.mat'")
    delta = _num(m.group(1))
    phi = _num(m.group(2)) % 360.0
    if phi >= 360.0:
        phi -= 360.0
    if delta < 0:
        raise DatasetError(f"{path}: negative offset {delta:g} mm in the file name")
    return delta, phi


def _names(cols) -> list[str]:
    a = np.asarray(cols)
    if a.dtype.kind in "US" and a.ndim == 2:  # char matrix, one name per row
        return ["".join(r).strip() for r in a.tolist()]
    if a.ndim == 0:
        return [str(a.item()).strip()]
    return [str(x).strip() for x in a.ravel().tolist()]


def _field(st, name: str):
    if isinstance(st, dict):
        return st.get(name)
    return getattr(st, name, None)


def _fields(st) -> list[str]:
    if isinstance(st, dict):
        return list(st)
    return list(getattr(st, "_fieldnames", []) or [])


def _find_topic(mat: dict, path: str, variable: str):
    if variable in mat:
        return mat[variable]
    for k, v in mat.items():
        if k.startswith("__"):
            continue
        f = _fields(v)
        if "data" in f and "columns" in f:
            return v
    raise DatasetError(
        f"{path}: no pressure topic (a struct '{variable}' with fields data and columns)"
    )


def chamber_columns(names: list[str], path: str) -> list[int]:
    """Indices of chambers 1..N among the column names (see the module docstring)."""
    low = [n.lower() for n in names]
    serial = "p0" in low

    def cands(ch: int) -> list[str]:
        return [f"p{ch - 1}"] if serial else [f"p{ch}", f"p{ch}_pa", f"ch{ch}", f"chamber{ch}"]

    hits = {}
    for ch in range(1, N_CHAMBERS_MAX + 2):
        hit = [i for i, n in enumerate(low) if n in cands(ch)]
        if hit:
            hits[ch] = hit[0]
    n = 0
    while n + 1 in hits:
        n += 1
    if n < N_CHAMBERS_MIN or any(ch > n for ch in hits):
        ch = n + 1
        raise DatasetError(
            f"{path}: column for chamber {ch} ({' or '.join(cands(ch))}) not found "
            f"(columns: {', '.join(names)})"
        )
    if n > N_CHAMBERS_MAX:
        raise DatasetError(f"{path}: {n} chamber columns; a cup has {N_CHAMBERS_MIN}.."
                           f"{N_CHAMBERS_MAX} chambers")
    return [hits[ch] for ch in range(1, n + 1)]


def load_mat_pose(
    path: str | os.PathLike[str],
    tare_samples: int = 10,
    moving_average: int = 1,
    variable: str = "pressure",
) -> Dataset:
    """One pose's log as a :class:`Dataset` (phi and delta from the file name)."""
    sio = _scipy_io()
    p = str(path)
    delta, phi = parse_pose_name(p)
    try:
        mat = sio.loadmat(p, squeeze_me=True, struct_as_record=False)
    except FileNotFoundError:
        raise DatasetError(f"{p}: file not found") from None
    except Exception as exc:  # scipy raises several types for corrupt files
        raise DatasetError(f"{p}: not a readable MATLAB file ({type(exc).__name__})") from None
    topic = _find_topic(mat, p, variable)
    data = _field(topic, "data")
    cols = _field(topic, "columns")
    if data is None or cols is None:
        raise DatasetError(f"{p}: the pressure topic needs fields data and columns")
    try:
        data = np.asarray(data, dtype=np.float64)
    except (TypeError, ValueError):
        raise DatasetError(f"{p}: data is not a numeric matrix") from None
    names = _names(cols)
    if data.ndim == 1:
        data = data.reshape(1, -1) if data.size == len(names) else data.reshape(-1, 1)
    if data.ndim != 2 or data.shape[1] != len(names):
        raise DatasetError(
            f"{p}: data has shape {data.shape} but there are {len(names)} column names"
        )
    idx = chamber_columns(names, p)
    units = _field(topic, "units")
    scale = 1.0
    if units is not None:
        u = str(np.asarray(units).item() if np.ndim(units) == 0 else units).strip().lower()
        if u not in UNITS:
            raise DatasetError(f"{p}: unknown units {u!r} (Pa, hPa, kPa or psi)")
        scale = UNITS[u]
    pres = data[:, idx] * scale
    tare_field = _field(topic, "p_atm")
    if tare_field is None:
        tare_field = _field(topic, "tare")
    atm_col = [i for i, n in enumerate(names) if n.lower() in ATM_COLUMNS]
    if tare_field is None and atm_col:
        # one atmospheric / tare value per sample, as in the dataset CSV's p_atm_pa
        atm = data[:, atm_col[0]] * scale
        if not np.all(np.isfinite(atm)):
            r = int(np.argwhere(~np.isfinite(atm))[0][0])
            raise DatasetError(f"{p}: sample {r + 1}, column {names[atm_col[0]]}: not finite")
        tare = atm[:, None]
    elif tare_field is not None:
        nch = len(idx)
        if np.asarray(tare_field).size not in (1, nch):
            raise DatasetError(f"{p}: p_atm/tare must be a scalar or {nch} values")
        tare = np.broadcast_to(np.asarray(tare_field, dtype=np.float64).ravel() * scale, (nch,))
    else:
        if tare_samples < 1 or pres.shape[0] <= tare_samples:
            raise DatasetError(
                f"{p}: {pres.shape[0]} samples, need more than the {tare_samples} tare samples"
            )
        tare = pres[:tare_samples].mean(axis=0)
        pres = pres[tare_samples:]
    bad = ~np.isfinite(pres)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise DatasetError(f"{p}: sample {r + 1}, chamber {c + 1}: not a finite number")
    if not np.all(np.isfinite(tare)):
        raise DatasetError(f"{p}: tare is not finite")
    gauge = pres - tare
    w = int(moving_average)
    if w > 1:
        if gauge.shape[0] < w:
            raise DatasetError(f"{p}: fewer samples than the {w}-sample moving average")
        k = np.ones(w) / w
        gauge = np.stack([np.convolve(gauge[:, j], k, mode="valid")
                          for j in range(gauge.shape[1])], 1)
    if tare.ndim == 2:  # per-sample column: p_atm row by row (trimmed like the average)
        p_atm = tare[w - 1:, 0] if w > 1 else tare[:, 0]
    else:
        p_atm = np.full(gauge.shape[0], float(np.mean(tare)))
    p_abs = gauge + p_atm[:, None]
    for arr, what in ((p_abs, "pressure"), (p_atm, "tare")):
        out = (arr < 0) | (arr > P_MAX_PA)
        if out.any():
            r = int(np.argwhere(out)[0][0])
            raise DatasetError(
                f"{p}: sample {r + 1}: {what} outside the sensor range 0..{P_MAX_PA:g} Pa "
                "(check units)"
            )
    n = p_abs.shape[0]
    return Dataset(
        p=p_abs,
        p_atm=p_atm,
        phi_deg=np.full(n, phi),
        delta_mm=np.full(n, delta),
        pose_id=np.zeros(n, dtype=np.int64),
        name=p,
        sha256=hashlib.sha256(Path(p).read_bytes()).hexdigest(),
    )


def mat_files(path: str | os.PathLike[str]) -> list[Path]:
    """The .mat files of a directory (sorted by name) or the single file given."""
    pth = Path(path)
    if pth.is_dir():
        files = sorted(pth.glob("*.mat"))
        if not files:
            raise DatasetError(f"{path}: no .mat files in this directory")
        return files
    return [pth]


def load_mat_logs(
    paths: Iterable[str | os.PathLike[str]],
    tare_samples: int = 10,
    moving_average: int = 1,
) -> Dataset:
    """Concatenate per-pose logs; pose_id = position in ``paths``; sha256 over all files."""
    parts = [load_mat_pose(p, tare_samples, moving_average) for p in paths]
    if not parts:
        raise DatasetError("no MATLAB logs given")
    for d in parts[1:]:
        if d.n_chambers != parts[0].n_chambers:
            raise DatasetError(f"{d.name}: {d.n_chambers} chambers, but {parts[0].name} has "
                               f"{parts[0].n_chambers}")
    h = hashlib.sha256()
    for d in parts:
        h.update(Path(d.name).name.encode() + b"\0" + bytes.fromhex(d.sha256))
    name = str(Path(parts[0].name).parent) if len(parts) > 1 else parts[0].name
    return Dataset(
        p=np.concatenate([d.p for d in parts]),
        p_atm=np.concatenate([d.p_atm for d in parts]),
        phi_deg=np.concatenate([d.phi_deg for d in parts]),
        delta_mm=np.concatenate([d.delta_mm for d in parts]),
        pose_id=np.concatenate([np.full(len(d), i, dtype=np.int64) for i, d in enumerate(parts)]),
        name=name,
        sha256=h.hexdigest(),
    )
