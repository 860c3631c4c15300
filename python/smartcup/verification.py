"""Bit-exactness verification of an engine against the Python integer reference.

An engine is a session of an integer predictor of :mod:`smartcup.predictors` (the host C
core ``c``/``host``, a ``device``, the reference ``int`` itself); one path serves them all:

- :func:`generate_vectors` builds the vector set: boundaries, every dataset sample, random;
- :func:`compare_outputs` compares one chunk of engine outputs with the reference (the
  ``int`` predictor's session); :func:`locate_divergence` names the first differing
  intermediate (layer and channel) from two traces;
- :func:`run_verification` streams the vectors in chunks through both and returns a
  :class:`VerifyResult` (``.to_json()`` for ``--json``);
- :func:`verify` is ``smartcup verify``'s whole run: the engine's own vector preparation
  (``session.verify_vectors``), :func:`run_verification`, then the engine's report
  (``session.verify_report`` -> :class:`VerifyReport`: its label and extra lines and JSON
  fields; a device adds frames, latency, the sensor path).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from smartcup.errors import SmartcupError
from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.constants import INT32_MAX, INT32_MIN, NO_ANGLE, P_MAX_CPA
from smartcup.fixedpoint.intmodel import IntModel
from smartcup.fixedpoint.modelhash import model_hash
from smartcup.predictors import IntegerSession, IntSession, Outputs

DEFAULT_VECTORS = 1_000_000
CHUNK = 16384


# ------------------------------------------------------------------ the vector set


@dataclass
class VectorSet:
    """Gauge vectors (N, n chambers) int32 cPa with a per-vector eq. 1 dead-band (N,) uint32, and
    the name of the group each vector came from (``groups[k] = (name, start, stop)``)."""

    g: np.ndarray
    deadband: np.ndarray
    groups: list[tuple[str, int, int]] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.g.shape[0])

    def group_of(self, k: int) -> str:
        for name, a, b in self.groups:
            if a <= k < b:
                return name
        return "?"

    def chunks(self, size: int = CHUNK) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
        for a in range(0, len(self), size):
            yield a, self.g[a : a + size], self.deadband[a : a + size]


def _product(values: list[int], n: int = 4) -> np.ndarray:
    """Every combination of ``values`` over min(n, 4) chambers; for n > 4 the chambers
    past the fourth repeat the first ones' columns in reverse row order."""
    v = np.asarray(values, dtype=np.int64)
    k = min(n, 4)
    grid = np.stack(np.meshgrid(*([v] * k), indexing="ij"), axis=-1).reshape(-1, k)
    if n <= 4:
        return grid
    return np.concatenate([grid, grid[::-1, : n - 4]], axis=1)


def _n_chambers(im: IntModel | None) -> int:
    return 4 if im is None else im.n_chambers


def _eq1_mag(g: np.ndarray, im: IntModel | None) -> np.ndarray:
    """|v| of eq. 1 in dead-band units (|v| / 2**db_shift), float, g unclamped in range."""
    gf = np.asarray(g, dtype=np.float64)
    if im is None or (im.eq1.n == 4 and im.eq1.shift == 0):
        vx = (gf[:, 1] + gf[:, 2]) - (gf[:, 0] + gf[:, 3])  # eq. 1 (unclamped: g is in range)
        vy = (gf[:, 0] + gf[:, 1]) - (gf[:, 2] + gf[:, 3])
        return np.hypot(vx, vy)
    e = im.eq1
    t = gf / 2.0**e.shift
    return np.hypot(t @ np.asarray(e.cx, np.float64), t @ np.asarray(e.cy, np.float64)) \
        / 2.0**e.db_shift


def boundary_vectors(im: IntModel | None = None) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Deterministic boundary groups: (name, g (n, chambers), deadband (n,))."""
    pmax = P_MAX_CPA
    nc = _n_chambers(im)
    out: list[tuple[str, np.ndarray, np.ndarray]] = []
    # every combination of special values per chamber: zero, +-1, full scale, one past it
    # (saturating), int32 extremes; p and tare at 0 / full scale give 0 and +-full scale.
    special = [INT32_MIN, INT32_MIN + 1, -pmax - 1, -pmax, -1, 0, 1, pmax, pmax + 1, INT32_MAX]
    g = _product(special, nc)
    dbs = np.array([0, 1, 2000, 0xFFFFFFFF], dtype=np.int64)
    out.append(("special values (zero, full scale, tare extremes, saturating)", g,
                dbs[np.arange(len(g)) % len(dbs)]))
    lin = np.unique(np.concatenate([np.linspace(-pmax, pmax, 2001).round().astype(np.int64),
                                    np.arange(-2048, 2049)]))
    out.append(("all chambers equal", np.repeat(lin[:, None], nc, axis=1), np.zeros(len(lin))))
    # one chamber open (0), the others sealed at -x; also one at full vacuum
    xs = np.unique(np.geomspace(1, pmax, 400).round().astype(np.int64))
    rows = []
    for c in range(nc):
        blk = -np.repeat(xs[:, None], nc, axis=1)
        blk[:, c] = 0
        rows.append(blk)
        blk2 = np.zeros((len(xs), nc), dtype=np.int64)
        blk2[:, c] = -xs
        rows.append(blk2)
    g = np.concatenate(rows)
    out.append(("one chamber open / one sealed", g, np.zeros(len(g))))
    # eq. 1 vectors on the octant boundaries (|vx| == |vy|, vx == 0, vy == 0) and
    # dead-band ties (|v| == deadband exactly, and one either side)
    s = np.arange(-3000, 3001, 7, dtype=np.int64)
    oct_rows = [np.stack([s, 0 * s, s, 0 * s], 1), np.stack([s, 0 * s, 0 * s, 0 * s], 1),
                np.stack([0 * s, s, 0 * s, 0 * s], 1), np.stack([s, s, 0 * s, 0 * s], 1)]
    g = np.concatenate(oct_rows)
    if nc == 4:
        vx, vy = ref.eq1_vector(g)
        r = np.floor(np.sqrt((vx * vx + vy * vy).astype(np.float64))).astype(np.int64)
    else:
        assert im is not None
        # the same patterns over the first chambers (zeros beyond), and each chamber alone
        g = np.concatenate([g, np.zeros((len(g), 4), dtype=np.int64)], axis=1)[:, :nc]
        alone = [np.zeros((len(s), nc), dtype=np.int64) for _ in range(nc)]
        for c, blk in enumerate(alone):
            blk[:, c] = s
        g = np.concatenate([g, *alone])
        vx, vy = ref.eq1_vector(g, im.eq1)
        mag = np.sqrt((vx * vx + vy * vy).astype(np.float64))
        r = np.floor(mag / 2.0**im.eq1.db_shift).astype(np.int64)  # (r << e) <= |v|
    db = np.concatenate([r, r + 1, np.maximum(r - 1, 0), np.zeros_like(r)])
    out.append(("eq. 1 octant boundaries and dead-band ties", np.tile(g, (4, 1)), db))
    if nc != 4:
        assert im is not None
        # eq. 1's largest |v|: every sign pattern of full-scale (and beyond) pressures
        signs = ((np.arange(2**nc)[:, None] >> np.arange(nc)[None, :]) & 1) * 2 - 1
        g = np.concatenate([signs * pmax, signs * (pmax + 1), np.where(signs > 0, INT32_MAX,
                                                                        INT32_MIN)])
        vx, vy = ref.eq1_vector(g, im.eq1)
        mag = np.sqrt((vx * vx + vy * vy).astype(np.float64))
        r = np.floor(mag / 2.0**im.eq1.db_shift).astype(np.int64)
        big = np.full(len(g), 0xFFFFFFFF, dtype=np.int64)
        edge = np.full(len(g), 1 << (32 - im.eq1.db_shift), dtype=np.int64)
        g = np.tile(g, (6, 1))
        db = np.concatenate([np.zeros(len(r), dtype=np.int64), r, r + 1, big, edge, edge - 1])
        out.append(("eq. 1 largest |v| and dead-band limits", g, np.clip(db, 0, 0xFFFFFFFF)))
    if im is not None:
        # input-stage rounding ties: g = (2j + 1) * 2**(k-1) exactly, both signs
        ks = [int(k) for k in im.in_shift]
        j = np.arange(-600, 600, dtype=np.int64)
        cols = [((2 * j + 1) << (k - 1)) if k > 0 else j for k in ks]
        g = np.stack(cols, axis=1)
        g = np.concatenate([g, g[:, ::-1] if len(set(ks)) == 1 else g])
        g = np.clip(g, -pmax, pmax)
        out.append(("input rounding ties", g, np.zeros(len(g))))
    return [(n, np.asarray(a, dtype=np.int64), np.asarray(d, dtype=np.int64)) for n, a, d in out]


def dataset_gauge_cpa(dataset: Any) -> np.ndarray:
    """Every sample of a dataset as gauge cPa: rint(100 * (p - p_atm))."""
    gpa = getattr(dataset, "gauge_pa", None)
    if callable(gpa):
        gpa = gpa()
    if gpa is None:
        gpa = np.asarray(dataset.p, dtype=np.float64) - np.asarray(dataset.p_atm)[:, None]
    return ref.pa_to_cpa(gpa)


def random_vectors(n: int, rng: np.random.Generator, im: IntModel | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Half: p and tare uniform in 0..SC_P_MAX_CPA (g = p - tare, the whole sensor range);
    half (with a model): g uniform over the model's int16 input range, where the network
    is not saturated. Dead-band 0 for half the vectors, else uniform up to 1.5 |v|."""
    n_in = n // 2 if im is not None else n
    nc = _n_chambers(im)
    p = rng.integers(0, P_MAX_CPA + 1, size=(n_in, nc), dtype=np.int32)
    t = rng.integers(0, P_MAX_CPA + 1, size=(n_in, nc), dtype=np.int32)
    parts = [p - t]
    if im is not None:
        span = np.array([min(32767 << int(k), P_MAX_CPA) for k in im.in_shift], dtype=np.int64)
        parts.append(rng.integers(-span, span + 1, size=(n - n_in, nc)).astype(np.int32))
    g = np.concatenate(parts)
    mag = _eq1_mag(g, im)
    db = np.where(rng.random(n) < 0.5, 0.0, np.floor(rng.random(n) * 1.5 * mag))
    return g, db.astype(np.uint32)


def _thin(g: np.ndarray, db: np.ndarray, keep: int) -> tuple[np.ndarray, np.ndarray]:
    """``keep`` evenly spaced rows (deterministic)."""
    if keep >= len(g):
        return g, db
    idx = np.unique(np.linspace(0, len(g) - 1, max(keep, 0)).round().astype(np.int64))
    return g[idx], db[idx]


def generate_vectors(n: int = DEFAULT_VECTORS, seed: int = 0, im: IntModel | None = None,
                     dataset: Any = None) -> VectorSet:
    """``n`` vectors: the boundary groups, then every dataset sample, then random vectors
    filling up to ``n``. Every dataset sample is always included (the set has
    ``max(n, dataset size)`` vectors); when boundaries + dataset exceed ``n`` (small runs,
    e.g. on a device) the boundary groups are thinned evenly to the room left."""
    groups: list[tuple[str, np.ndarray, np.ndarray]] = list(boundary_vectors(im))
    data_groups: list[tuple[str, np.ndarray, np.ndarray]] = []
    if dataset is not None:
        gd = dataset_gauge_cpa(dataset)
        data_groups.append(("dataset samples", gd, np.zeros(len(gd), dtype=np.int64)))
    room = max(n - sum(len(g) for _, g, _ in data_groups), 0)
    used = sum(len(g) for _, g, _ in groups)
    if used > room:
        shares = [len(g) * room // used for _, g, _ in groups]
        groups = [(name, *_thin(g, db, k)) for (name, g, db), k in zip(groups, shares,
                                                                       strict=True)]
        groups = [x for x in groups if len(x[1])]
    groups += data_groups
    used = sum(len(g) for _, g, _ in groups)
    if n - used > 0:
        g, db = random_vectors(n - used, np.random.default_rng(seed), im)
        groups.append(("random", g, db))
    gs, dbs, spans, pos = [], [], [], 0
    for name, g, db in groups:
        gs.append(g)
        dbs.append(db)
        spans.append((name, pos, pos + len(g)))
        pos += len(g)
    if not gs:
        z = np.zeros((0, _n_chambers(im)), dtype=np.int32)
        return VectorSet(z, np.zeros(0, dtype=np.uint32), [])
    return VectorSet(np.concatenate(gs).astype(np.int32), np.concatenate(dbs).astype(np.uint32),
                     spans)


# ------------------------------------------------------------------ comparison


@dataclass
class Mismatch:
    index: int
    group: str
    g: list[int]
    deadband: int
    where: str  # "eq1", "mlp" or "trace"
    expected: int
    got: int
    diverged_at: str = ""  # e.g. "acc2[5] (trace index 41)"

    def describe(self) -> str:
        s = (f"first mismatch: vector {self.index} ({self.group}) g_cpa={self.g} "
             f"deadband_cpa={self.deadband}: {self.where} expected {self.expected}, got {self.got}")
        if self.diverged_at:
            s += f"; paths diverged at {self.diverged_at}"
        return s


@dataclass
class VerifyResult:
    engine: str
    vectors: int
    model_hash: str
    mismatches: int = 0
    eq1_mismatches: int = 0
    mlp_mismatches: int = 0
    trace_mismatches: int | None = None
    seconds: float = 0.0
    first: Mismatch | None = None

    @property
    def vectors_per_s(self) -> float:
        return self.vectors / self.seconds if self.seconds > 0 else float("inf")

    def mismatch_summary(self) -> str:
        """``mismatches: N (model_based_int A, mlp_int B[, trace C])`` for the CLI reports."""
        trace = f", trace {self.trace_mismatches}" if self.trace_mismatches is not None else ""
        return (f"mismatches: {self.mismatches} (model_based_int {self.eq1_mismatches}, "
                f"mlp_int {self.mlp_mismatches}{trace})")

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "engine": self.engine, "vectors": self.vectors, "mismatches": self.mismatches,
            "model_hash": self.model_hash,
            "methods": {"model_based_int": {"mismatches": self.eq1_mismatches},
                        "mlp_int": {"mismatches": self.mlp_mismatches}},
            "seconds": round(self.seconds, 3), "vectors_per_s": round(self.vectors_per_s, 1),
        }
        if self.trace_mismatches is not None:
            d["trace_mismatches"] = self.trace_mismatches
        if self.first is not None:
            d["first_mismatch"] = {k: v for k, v in self.first.__dict__.items()}
        return d


def checked_outputs(layers: bool) -> str:
    """What a verify run compares, for the CLI reports."""
    return "eq. 1 + MLP outputs" + (" + every MLP intermediate" if layers else "")


def locate_divergence(im: IntModel, expected: np.ndarray, got: np.ndarray) -> str:
    """Name the first differing trace entry, e.g. 'acc2[5] (trace index 41)'."""
    diff = np.flatnonzero(np.asarray(expected, dtype=np.int64) != np.asarray(got, dtype=np.int64))
    if diff.size == 0:
        return ""
    k = int(diff[0])
    for name, start, length in im.trace_layout():
        if start <= k < start + length:
            return f"{name}[{k - start}] (trace index {k}: expected {int(expected[k])}, got " \
                   f"{int(got[k])})"
    return f"trace index {k}"


def compare_outputs(ref_out: Outputs, out: Outputs, want_trace: bool
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boolean arrays (eq1_bad, mlp_bad, trace_bad) of one chunk: engine vs reference."""
    r_eq1 = np.asarray(ref_out.cdeg("eq1"), dtype=np.int64)
    eq1_bad = np.asarray(out.cdeg("eq1"), dtype=np.int64) != r_eq1
    mlp_bad = np.asarray(out.cdeg("mlp"), dtype=np.int64) != np.asarray(ref_out.cdeg("mlp"),
                                                                       dtype=np.int64)
    if want_trace and out.trace is not None and ref_out.trace is not None:
        trace_bad = (np.asarray(out.trace, dtype=np.int64) != ref_out.trace).any(axis=1)
    else:
        trace_bad = np.zeros(len(r_eq1), dtype=bool)
    return eq1_bad, mlp_bad, trace_bad


def run_verification(engine: IntegerSession, im: IntModel, vectors: VectorSet, layers: bool = False,
                     chunk: int = CHUNK, progress: bool = True) -> VerifyResult:
    """Stream ``vectors`` through the engine and the reference; count every mismatch and
    describe the first one (with the layer where the paths diverged when the engine can
    trace)."""
    want = model_hash(im)
    got_hash = engine.model_hash()
    if got_hash != want:
        raise SmartcupError(
            f"{engine.name} engine runs model {got_hash}, the reference model is {want}: "
            "flash or export the same model first"
        )
    if layers and not engine.supports_trace:
        raise SmartcupError(f"the {engine.name} engine cannot trace layers (--layers)")
    res = VerifyResult(engine.name, len(vectors), want,
                       trace_mismatches=0 if layers else None)
    try:
        from threadpoolctl import threadpool_limits

        limiter: Any = threadpool_limits(1)  # small matmuls: BLAS threads only contend
    except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
        import contextlib

        limiter = contextlib.nullcontext()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(vectors), unit="vec", unit_scale=True, disable=None, leave=False,
                   desc=f"verify {engine.name}")
    t0 = time.perf_counter()
    # The engine runs in a worker thread (ctypes and serial I/O release the GIL) while the
    # main thread computes the reference of the same chunk.
    from concurrent.futures import ThreadPoolExecutor

    reference = IntSession.of_int_model(im)
    with limiter, ThreadPoolExecutor(max_workers=1) as pool:
        for off, g, db in vectors.chunks(chunk):
            fut = pool.submit(engine.predict_cpa, g, db, trace=layers)
            r = reference.predict_cpa(g, db, trace=layers)
            r_eq1, r_mlp, r_trace = r.cdeg("eq1"), r.cdeg("mlp"), r.trace
            out = fut.result()
            eq1_bad, mlp_bad, trace_bad = compare_outputs(r, out, layers)
            res.eq1_mismatches += int(eq1_bad.sum())
            res.mlp_mismatches += int(mlp_bad.sum())
            any_bad = eq1_bad | mlp_bad | trace_bad
            if layers:
                res.trace_mismatches = (res.trace_mismatches or 0) + int(trace_bad.sum())
            res.mismatches += int(any_bad.sum())
            if res.first is None and any_bad.any():
                k = int(np.flatnonzero(any_bad)[0])
                if eq1_bad[k]:
                    where, exp, got = "eq1", int(r_eq1[k]), int(out.cdeg("eq1")[k])
                elif mlp_bad[k]:
                    where, exp, got = "mlp", int(r_mlp[k]), int(out.cdeg("mlp")[k])
                else:
                    where, exp, got = "trace", int(r_mlp[k]), int(out.cdeg("mlp")[k])
                res.first = Mismatch(off + k, vectors.group_of(off + k),
                                     [int(v) for v in g[k]], int(db[k]), where, exp, got)
                if where != "eq1" and engine.supports_trace:
                    e_tr = r_trace[k] if r_trace is not None else \
                        reference.trace(g[k : k + 1])[0]
                    g_tr = out.trace[k] if out.trace is not None else engine.trace(g[k : k + 1])[0]
                    res.first.diverged_at = locate_divergence(im, e_tr, g_tr)
                elif where == "eq1":
                    vx, vy = ref.eq1_vector(g[k : k + 1], im.eq1)
                    res.first.diverged_at = (
                        f"eq. 1 (vx={int(vx[0])}, vy={int(vy[0])}"
                        + (", dead-band)" if exp == NO_ANGLE or got == NO_ANGLE else ", atan2)"))
            if bar is not None:
                bar.update(len(g))
    res.seconds = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    return res


@dataclass
class VerifyReport:
    """What an engine adds to the report of a run: ``label`` (the engine as printed after
    ``verify --engine``), stdout lines after the mismatch summary, stderr lines after the
    first mismatch, JSON fields, and whether its own extra checks failed."""

    label: str
    lines: list[str] = field(default_factory=list)
    err_lines: list[str] = field(default_factory=list)
    json: dict[str, Any] = field(default_factory=dict)
    failed: bool = False


def engine_report(res: VerifyResult) -> VerifyReport:
    """The report of an engine with nothing to add: its name and its speed."""
    return VerifyReport(res.engine,
                        [f"  {res.vectors_per_s:,.0f} vectors/s ({res.seconds:.2f} s)"])


def verify(engine: IntegerSession, im: IntModel, vectors: VectorSet, layers: bool = False,
           seed: int = 0) -> tuple[VerifyResult, VerifyReport]:
    """One verification run of an open engine: the engine's vector preparation
    (``verify_vectors``, if it has one), :func:`run_verification`, the engine's report
    (``verify_report``, else :func:`engine_report`)."""
    prepare = getattr(engine, "verify_vectors", None)
    if prepare is not None:
        vectors = prepare(vectors)
    res = run_verification(engine, im, vectors, layers=layers)
    report = getattr(engine, "verify_report", None)
    rep = report(res, im, vectors, seed) if report is not None else engine_report(res)
    return res, rep


def print_report(res: VerifyResult, rep: VerifyReport, layers: bool) -> None:
    """The lines of ``smartcup verify``: header, mismatch summary, the engine's lines; the
    first mismatch and the engine's error lines on stderr."""
    import sys

    print(f"verify --engine {rep.label}: model {res.model_hash}, {res.vectors} vectors "
          f"({checked_outputs(layers)})")
    print("  " + res.mismatch_summary())
    for line in rep.lines:
        print(line)
    if res.first is not None:
        print("  " + res.first.describe(), file=sys.stderr)
    for line in rep.err_lines:
        print(line, file=sys.stderr)


def report_json(res: VerifyResult, rep: VerifyReport) -> dict[str, Any]:
    """``--json``: the result's fields and the engine's."""
    d = res.to_json()
    d.update(rep.json)
    return d
