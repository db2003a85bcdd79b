"""``convexterrain bench``: the ``fast`` solver against the floor, the other solvers and the peers.

Every figure is the median of ``repeats`` runs in this process, every comparison a ratio
measured in the same run, and every row checks that its solvers reached the same
objective (a wrong fast answer is worse than a slow one): ``agrees`` is false when a
solver's F exceeds the best F of its row by more than ``AGREE_RTOL`` relative.
BLAS is limited to one thread (threadpoolctl) so that ratios do not depend on how many
cores other processes leave free. Peak memory is ``tracemalloc``'s peak of one run, except in
the n-scaling rows, which report the peak resident memory (:class:`_PeakRSS`).

Rows: Eq. (3) (fast, Clarabel on compressed and raw X, SCS, mm, skglm, celer, the
floor G = XᵀX plus one Cholesky of G); full TRAL at the paper's λ and at a λ that zeros
about half the modalities; fit time versus n through the chunked statistics; a λ path
of 20 values against 20 cold fits; prediction throughput and single-frame latency. The full
plan's n = 4·10⁶ × 500 row writes a 15 GiB memmap to the temporary directory (``TMPDIR``),
and says so instead when there is not enough free space.
skglm and celer are optional (``pip install convexterrain[bench]``); when absent their
rows say so.
"""

from __future__ import annotations

import copy
import csv
import io
import platform
import statistics
import time
import tracemalloc
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import provenance
from ._io import atomic_write
from .data.synthetic import make_tral_instance
from .errors import DataError
from .estimators import TRAL, ExistenceWarning
from .solvers import fast, representation_learning, solve
from .tral import TRALProblem
from .tral.chunked import SufficientStatistics
from .tral.objective import tral_objective
from .tral.stats import LeastSquaresData
from .tral.thresholds import lambda_max, modality_thresholds

AGREE_RTOL = 1e-8
# The floor takes a fraction of a second: always the median of this many runs (it is the
# denominator of the full-TRAL ratios, and one run of it varied 0.08–0.25 s on a shared machine).
FLOOR_REPEATS = 5
EQ3_SIZES = (64,) * 6 + (32,) * 4 + (8,) * 2  # the 12 modalities, d = 528


@dataclass
class Row:
    section: str
    method: str
    seconds: float
    ratio: float
    ratio_to: str
    objective: float
    agrees: bool | None
    peak_mb: float
    note: str = ""


def _measure(fn: Callable[[], object], repeats: int) -> tuple[float, object, float]:
    """(median seconds of ``repeats`` timed runs, last result, peak MB of one extra traced run).

    The memory run is separate because tracemalloc slows Python-level loops severalfold.
    """
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return statistics.median(times), out, peak


def _finish(section: str, entries: list[tuple[str, float, float, float, str]], ref: str) -> list[Row]:
    """Ratios to the ``ref`` entry and the agreement check against the row's best F."""
    ref_t = next(t for name, t, _, _, _ in entries if name == ref)
    finite = [f for _, _, f, _, _ in entries if np.isfinite(f)]
    best = min(finite) if finite else float("nan")
    rows = []
    for name, t, f, peak, note in entries:
        agrees = None if not np.isfinite(f) else bool(f - best <= AGREE_RTOL * max(1.0, abs(best)))
        rows.append(Row(section, name, t, t / ref_t if ref_t > 0 else float("nan"), ref, f, agrees, peak, note))
    return rows


def _eq3_objective(V, X, Z, sizes, lam1) -> float:
    return tral_objective(V, np.zeros((Z.shape[1], 1)), X, np.zeros((X.shape[0], 1)), Z, sizes, lam1, 0.0)


def _peer_group_lasso(kind: str, X, Z, sizes, lam1) -> np.ndarray:
    """One group lasso per column of Z, α = λ1/(2n) (docs/mathematics.md §2), tolerance tight."""
    n = X.shape[0]
    edges = np.cumsum((0,) + tuple(sizes))
    groups = [list(range(a, b)) for a, b in zip(edges[:-1], edges[1:])]
    V = np.zeros((X.shape[1], Z.shape[1]))
    for i in range(Z.shape[1]):
        if kind == "celer":
            from celer import GroupLasso

            est = GroupLasso(groups=groups, alpha=lam1 / (2 * n), fit_intercept=False, tol=1e-12, max_iter=1000)
        else:
            from skglm import GroupLasso

            est = GroupLasso(groups=groups, alpha=lam1 / (2 * n), fit_intercept=False, tol=1e-12, max_iter=1000)
        est.fit(X, Z[:, i])
        V[:, i] = est.coef_
    return V


def _peer_available(name: str) -> bool:
    try:
        __import__(name)
    except ImportError:
        return False
    return True


def bench_eq3(n: int, repeats: int, slow: bool, peers: bool = True, shrink: int = 1) -> list[Row]:
    """Eq. (3) on the issue's 12 modalities, each ``shrink`` times narrower (1: d = 528)."""
    ds = make_tral_instance(n=n, modality_sizes=tuple(s // shrink for s in EQ3_SIZES), n_classes=5, n_controls=2,
                            n_informative=6, seed=0)
    X, Z, sizes = ds.X, ds.Z, ds.modality_sizes
    lam1 = 0.05 * lambda_max(X, Z, sizes)

    def floor():
        G = X.T @ X
        return np.linalg.cholesky(G)

    def fast_fit():
        data = LeastSquaresData.raw(X, np.zeros((n, 1)), Z)
        return fast.representation_step(data, sizes, lam1, rtol=1e-9).x

    entries = []
    t, _, peak = _measure(floor, max(repeats, FLOOR_REPEATS))
    entries.append(("floor: G = XᵀX + Cholesky", t, float("nan"), peak, ""))
    solvers: list[tuple[str, Callable[[], np.ndarray], str]] = [
        ("fast", fast_fit, "relative gap 1e-9"),
        ("clarabel (compressed)", lambda: representation_learning(X, Z, sizes, lam1, "clarabel"), ""),
        ("scs (compressed)", lambda: representation_learning(X, Z, sizes, lam1, "scs"), ""),
    ]
    for peer in ("skglm", "celer"):
        if not peers:
            entries.append((peer, float("nan"), float("nan"), 0.0, "skipped by --quick"))
        elif _peer_available(peer):
            solvers.append((peer, lambda p=peer: _peer_group_lasso(p, X, Z, sizes, lam1), "tol 1e-12, per column"))
        else:
            entries.append((peer, float("nan"), float("nan"), 0.0, "not installed (pip install convexterrain[bench])"))
    if slow:  # the slowest last
        solvers.append(("mm", lambda: representation_learning(X, Z, sizes, lam1, "mm", tol=1e-12), "tol 1e-12"))
        solvers.append(("clarabel (raw X)", lambda: _clarabel_raw(X, Z, sizes, lam1), "cvxpy on n × d"))
    for name, fn, note in solvers:
        t, V, peak = _measure(fn, repeats if name not in ("mm", "clarabel (raw X)") else 1)
        entries.append((name, t, _eq3_objective(V, X, Z, sizes, lam1), peak, note))
    ref = "celer" if peers and _peer_available("celer") else "floor: G = XᵀX + Cholesky"
    return _finish(f"Eq. (3), n = {n}, d = {X.shape[1]}, c = 5, λ1 = 5 % of λ_max", entries, ref)


def _clarabel_raw(X, Z, sizes, lam1):
    import cvxpy as cp

    V = cp.Variable((X.shape[1], Z.shape[1]))
    edges = np.cumsum((0,) + tuple(sizes))
    pen = sum(cp.norm(V[a:b, i], 2) for a, b in zip(edges[:-1], edges[1:]) for i in range(Z.shape[1]))
    cp.Problem(cp.Minimize(cp.sum_squares(X @ V - Z) + lam1 * pen)).solve(solver=cp.CLARABEL)
    return V.value


def _tral_instance(n: int, width: int):
    ds = make_tral_instance(n=n, modality_sizes=(width,) * 10, n_classes=5, n_controls=2, n_informative=4, seed=0)
    return ds.X, ds.Y, ds.Z, ds.modality_sizes


def bench_tral(n: int, width: int, repeats: int, slow: bool) -> list[Row]:
    X, Y, Z, sizes = _tral_instance(n, width)
    rows = []
    half = float(np.median(modality_thresholds(X, Z, sizes)))  # zeros about half the modalities in Eq. (3)
    for label, lam in (("paper λ = (0.1, 0.1)", 0.1), ("λ zeroing ~half the modalities", half)):
        def floor():
            return np.linalg.cholesky(X.T @ X)

        def fast_fit(lam=lam):
            p = TRALProblem(LeastSquaresData.raw(X, Y, Z), sizes, lam, lam)
            return solve(p, "fast", tol=1e-6, max_iter=500, time_limit=600)

        entries = []
        t, _, peak = _measure(floor, max(repeats, FLOOR_REPEATS))
        entries.append(("floor: G = XᵀX + Cholesky", t, float("nan"), peak, ""))
        t, res, peak = _measure(fast_fit, repeats)
        p = TRALProblem.from_arrays(X, Y, Z, sizes, lam, lam)
        cert = res.certificate
        note = (f"{res.status}; gaps V {cert['relative_v_step_gap']:.1e}, U {cert['relative_u_step_gap']:.1e}; "
                f"zero modalities {int(np.sum(p.a_norm.block_norms(res.V, res.U) == 0))}/{len(sizes)}")
        entries.append(("fast", t, p.objective(res.V, res.U), peak, note))
        if slow:
            t, res_mm, peak = _measure(lambda p=p: solve(p, "mm", tol=1e-10, max_iter=2000, time_limit=120), 1)
            entries.append(("mm", t, res_mm.objective, peak, f"{res_mm.status} after {res_mm.n_iter} iterations "
                            "(relative change 1e-10; no certificate)"))
        rows += _finish(f"full TRAL, {label}, n = {n}, d = {10 * width}", entries, "floor: G = XᵀX + Cholesky")
    return rows


class _PeakRSS:
    """Peak resident memory of this process while the block runs, sampled every 20 ms from
    /proc/self/status (Linux): anonymous memory (what the process allocated) and file-backed
    pages (a memmap's pages held in the page cache, clean and reclaimable without swap) apart.
    Elsewhere both stay NaN. tracemalloc sees neither BLAS's buffers nor a memmap's pages."""

    def __init__(self) -> None:
        self.anon_mb = self.file_mb = float("nan")

    @staticmethod
    def _read() -> tuple[float, float] | None:
        try:
            with open("/proc/self/status") as fh:
                kb = {k: float(v.split()[0]) for k, v in (ln.split(":", 1) for ln in fh) if k in ("RssAnon", "RssFile")}
            return kb["RssAnon"] / 1024, kb["RssFile"] / 1024
        except (OSError, KeyError, ValueError):
            return None

    def __enter__(self) -> _PeakRSS:
        import threading

        self._stop = threading.Event()
        first = self._read()
        if first is None:
            return self
        self.anon_mb, self.file_mb = first

        def sample() -> None:
            while not self._stop.wait(0.02):
                now = self._read()
                if now is not None:
                    self.anon_mb, self.file_mb = max(self.anon_mb, now[0]), max(self.file_mb, now[1])

        self._thread = threading.Thread(target=sample, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if hasattr(self, "_thread"):
            self._thread.join()


def _scaling_model(width: int, seed: int = 0) -> dict[str, np.ndarray]:
    """The model of :func:`~convexterrain.data.synthetic.make_tral_instance` (10 modalities of
    ``width``, the first 4 informative, c = 5, r = 2) with its parameters drawn once, so that
    rows can be generated chunk by chunk, for any n, without holding X."""
    rng = np.random.default_rng(seed)
    d_inf, c, r = 4 * width, 5, 2
    return {"means": rng.standard_normal((c, d_inf)), "w": 0.1 * rng.standard_normal((d_inf, r)),
            "b": rng.uniform(0.2, 1.5, (c, r))}


def _fill_rows(model: dict[str, np.ndarray], X: np.ndarray, Y: np.ndarray, Z: np.ndarray, chunk_rows: int,
               seed: int = 0, progress: str | None = None) -> None:
    """Rows of ``model`` written into X (n, d), Y (n, r), Z (n, c) (arrays or memmaps), one
    chunk at a time from its own random stream (SeedSequence([seed, k]))."""
    means, w, b = model["means"], model["w"], model["b"]
    c, d_inf = means.shape
    starts = range(0, X.shape[0], chunk_rows)
    if progress:
        from tqdm import tqdm

        starts = tqdm(starts, desc=progress, unit="chunk")
    for k, a in enumerate(starts):
        rng = np.random.default_rng(np.random.SeedSequence([seed, k]))
        m = min(chunk_rows, X.shape[0] - a)
        labels = rng.integers(0, c, m)
        x = rng.standard_normal((m, X.shape[1]))
        x[:, :d_inf] += means[labels]
        X[a : a + m] = x
        Y[a : a + m] = b[labels] + x[:, :d_inf] @ w + 0.1 * rng.standard_normal((m, w.shape[1]))
        Z[a : a + m] = 0.0
        Z[a + np.arange(m), labels] = 1.0


def _scaling_row(n: int, X, Y, Z, width: int, lam: float, chunk_rows: int, extra: str) -> tuple:
    """(label, total seconds, F, peak anon MB, note): the one pass and the solve on its statistics, timed apart."""
    sizes = (width,) * 10
    with _PeakRSS() as rss:
        t0 = time.perf_counter()
        stats = SufficientStatistics.from_arrays(X, Y, Z, chunk_rows=chunk_rows, progress=n >= 10**6)
        t_pass = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = solve(TRALProblem(stats.least_squares_data(), sizes, lam, lam), "fast", tol=1e-6, max_iter=500)
        t_solve = time.perf_counter() - t0
    note = (f"one pass {t_pass:.3g} s + solve on the statistics {t_solve:.3g} s ({res.n_iter} outer iterations, "
            f"{res.status}); peak RSS {rss.anon_mb:.0f} MB anonymous + {rss.file_mb:.0f} MB file-backed; {extra}")
    return (f"n = {n}", t_pass + t_solve, res.objective, rss.anon_mb, note)


def bench_scaling(ns: list[int], width: int, chunk_rows: int, memmap_ns: tuple[int, ...] = (),
                  memmap_dtype: str = "float64") -> list[Row]:
    """Fit time versus n through the chunked statistics, the pass and the solve timed apart.

    Every n draws its rows from one model (:func:`_scaling_model`) with λ scaled with n (the
    same per-sample penalty), so the solve on the statistics meets a similar problem at every
    n and "fit time grows only through the one pass" can be read off the two columns. The
    ``memmap_ns`` rows are written in chunks to a numpy memmap in a temporary directory
    (``tempfile``: set TMPDIR to choose the disk), checked for free space first and deleted
    afterwards; only the pass reads it. ``memmap_dtype="float32"`` halves the file; each
    chunk is widened to float64 before its products (:meth:`SufficientStatistics.update`).
    Peak memory is RSS (:class:`_PeakRSS`), the "peak MB" column its anonymous part.
    """
    import shutil
    import tempfile

    model = _scaling_model(width)
    d, entries = 10 * width, []
    for n in ns:
        X, Y, Z = np.empty((n, d)), np.empty((n, 2)), np.empty((n, 5))
        _fill_rows(model, X, Y, Z, chunk_rows)
        entries.append(_scaling_row(n, X, Y, Z, width, 0.1 * n / ns[0], chunk_rows, "in memory"))
        del X, Y, Z
    for n in memmap_ns:
        itemsize = np.dtype(memmap_dtype).itemsize
        need = n * (d + 7) * itemsize
        tmp = tempfile.gettempdir()
        free = shutil.disk_usage(tmp).free
        if free < 1.1 * need:
            entries.append((f"n = {n}", float("nan"), float("nan"), 0.0, f"memmap not run: needs {need / 2**30:.1f} "
                            f"GiB, {free / 2**30:.1f} GiB free in the temporary directory (set TMPDIR)"))
            continue
        folder = Path(tempfile.mkdtemp(prefix="convexterrain-bench-", dir=tmp))
        try:
            arrays = [np.lib.format.open_memmap(folder / f"{k}.npy", mode="w+", dtype=memmap_dtype, shape=(n, w))
                      for k, w in (("X", d), ("Y", 2), ("Z", 5))]
            t0 = time.perf_counter()
            _fill_rows(model, *arrays, chunk_rows, progress=f"writing the {n} x {d} memmap")
            for a in arrays:
                a.flush()
            t_write = time.perf_counter() - t0
            del arrays
            X, Y, Z = (np.load(folder / f"{k}.npy", mmap_mode="r") for k in ("X", "Y", "Z"))
            entries.append(_scaling_row(n, X, Y, Z, width, 0.1 * n / ns[0], chunk_rows,
                                        f"{memmap_dtype} memmap of {need / 2**30:.1f} GiB (written in {t_write:.0f} s, "
                                        "not counted; read back partly from the page cache)"))
            del X, Y, Z
        finally:
            shutil.rmtree(folder, ignore_errors=True)
    rows = _finish(f"fit time versus n (chunked statistics, d = {d}, {chunk_rows} rows per chunk)",
                   entries, f"n = {ns[0]}")
    for r in rows:
        r.agrees = None  # different problems: nothing to agree on
    return rows


def bench_path(n: int, width: int, n_lams: int, time_limit: float) -> list[Row]:
    """A warm-started λ path against cold fits at the same λ.

    The grid runs λ1 = λ2 from λ_max/20 to λ_max/200. Above about λ_max/10 the instances of
    this bench have F ≥ L_inf at every point the solvers reach (the existence certificate
    of docs/mathematics.md §10 fails): F then keeps decreasing as ‖U‖ grows, no partial
    optimum is approached and no solver can certify one, so such λ say nothing about speed.
    Eq. (4) is not convex, so a warm and a cold fit may stop at different partial optima:
    both objectives are reported, each certified by its own gaps.

    "One cold fit", the denominator of the issue's target "a path of 20 values: at most 4×
    one cold fit", is the cold fit at the grid's smallest λ: the densest solution, the
    point a path is usually said to cost "about one fit" of, and on this instance also the
    cheapest cold fit of the grid, so the strictest reading. Its time is the median of three
    ``TRAL.fit`` calls, each with the data preparation the path also does once, and the path's
    the median of three paths. The mean of the 20 cold fits is reported beside it (the note
    of the "cold fits" row).
    """
    X, Y, Z, sizes = _tral_instance(n, width)
    lmax = lambda_max(X, Z, sizes)
    grid = [(f * lmax, f * lmax) for f in np.geomspace(0.05, 0.005, n_lams)]
    opts = {"solver": "fast", "tol": 1e-6, "max_iter": 500, "time_limit": time_limit}
    terrain = Z.argmax(1)

    def path():
        return TRAL(**opts).path(X, Y, terrain, sizes, grid)

    def cold():
        return [TRAL(lam1=a, lam2=b, **opts).fit(X, Y, terrain, sizes).result_ for a, b in grid]

    before = _load()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExistenceWarning)  # counted in the note instead
        # The denominator of the row (docstring): the median of three cold fits at the smallest λ.
        t_one, _, _ = _measure(lambda: TRAL(lam1=grid[-1][0], lam2=grid[-1][1], **opts).fit(X, Y, terrain, sizes), 3)
        t_path, res_path, peak_p = _measure(path, 3)  # the median of three, as its denominator
        load = f"load average {before} → {_load()} on this machine"
        t_cold, res_cold, peak_c = _measure(cold, 1)
    rel = [(a.objective - b.objective) / max(1.0, abs(b.objective)) for a, b in zip(res_path, res_cold)]
    entries = [
        ("one cold fit (smallest λ)", t_one, float("nan"), 0.0, load),
        (f"path of {n_lams}, warm starts", t_path, float("nan"), peak_p,
         f"certified {sum(r.converged for r in res_path)}/{n_lams}; (F_path − F_cold)/F from {min(rel):.1e} to "
         f"{max(rel):.1e} (lower is better for the path); F_path at the last λ {res_path[-1].objective:.10g}"),
        (f"{n_lams} cold fits", t_cold, float("nan"), peak_c,
         f"certified {sum(r.converged for r in res_cold)}/{n_lams}; mean {t_cold / n_lams:.3g} s per fit, the path "
         f"{t_path / (t_cold / n_lams):.3g}× that mean; F_cold at the last λ {res_cold[-1].objective:.10g}"),
    ]
    return _finish(f"λ path, n = {n}, d = {10 * width}, λ1 = λ2 from λ_max/20 to λ_max/200", entries,
                   "one cold fit (smallest λ)")


#: The ten feature modalities of the project's implementation of the TRAL paper's features
#: (HOG, colour, LBP on colour and depth, elevation, normals, variance, IMU, odometry;
#: ``convexterrain.repro.default_dataset()``): d = 561. The paper does not print d.
PAPER_MODALITIES = (144, 144, 32, 59, 59, 23, 14, 24, 54, 8)


def _two_step_predict(model: TRAL, X: np.ndarray) -> np.ndarray:
    """What ``TRAL.predict`` did before the fused read-out: the general validation of the
    frames (twice: ``predict`` and ``decision_function`` each checked X) and (XV + b)U."""
    from ._validation import as_float_matrix

    as_float_matrix(X, "X")
    X = as_float_matrix(X, "X")
    return (X @ model.V_ + model.intercept_) @ model.U_


def _interleaved(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Median seconds of each function, run in turn ``repeats`` times (so that every row of a
    ratio saw the same load on a shared machine)."""
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: statistics.median(ts) for name, ts in times.items()}


def _peak_mb(fn: Callable[[], object]) -> float:
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return peak


def _load() -> str:
    try:
        import os

        return f"{os.getloadavg()[0]:.1f}"
    except OSError:  # pragma: no cover
        return "?"


def _batch_section(title: str, frames: np.ndarray, fns: dict[str, Callable[[], object]], repeats: int,
                   traced: tuple[str, ...]) -> list[Row]:
    """Rows of batch prediction against the read bound ``frames.sum()`` (one plain numpy pass
    over the same frames: nothing that reads them can be faster), all run in turn."""
    ref = f"read bound: frames.sum(), {frames.dtype}"
    n, gb = frames.shape[0], frames.nbytes / 1e9
    before = _load()
    times = _interleaved({ref: frames.sum, **fns}, repeats)
    entries = [(ref, times[ref], float("nan"), 0.0,
                f"{gb:.2f} GB at {gb / times[ref]:.3g} GB/s; load average {before} → {_load()} on this machine")]
    for name in fns:
        peak = _peak_mb(fns[name]) if name in traced else 0.0
        entries.append((name, times[name], float("nan"), peak, f"{n / times[name]:.3g} frames/s"))
    return _finish(title, entries, ref)


def bench_predict(sizes: tuple[int, ...], n_frames: int, repeats: int, label: str = "") -> list[Row]:
    """Batch throughput of ``TRAL.predict`` in float64 and float32 arithmetic, each as a ratio
    to the read bound of its frames measured in turn with it (float64 frames, then float32
    frames), beside the bare product ``X @ W + b``; and single-frame latency."""
    ds = make_tral_instance(n=2000, modality_sizes=sizes, n_classes=5, n_controls=2, n_informative=4, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExistenceWarning)
        model = TRAL(solver="fast", tol=1e-6).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    d = ds.X.shape[1]
    threaded = copy.copy(model).set_params(n_jobs=-1)  # one thread per CPU, the same fitted arrays
    every = f"n_jobs=-1: {threaded._threads()} threads"
    W, b = model.V_ @ model.U_, model.intercept_ @ model.U_
    W32, b32 = W.astype(np.float32), b.astype(np.float32)
    f32, head = np.float32, f"d = {d}{label}, r = 2, c = 5, {n_frames} frames"
    f64 = np.random.default_rng(1).standard_normal((n_frames, d))
    rows = _batch_section(f"prediction, float64 frames, {head}", f64, {
        "TRAL.predict": lambda: model.predict(f64),
        "TRAL.predict_terrain": lambda: model.predict_terrain(f64),
        "TRAL.predict(dtype=float32) (frames rounded per block)": lambda: model.predict(f64, dtype=f32),
        "x @ W + b (no validation)": lambda: f64 @ W + b,
    }, repeats, traced=("TRAL.predict",))
    t0 = time.perf_counter()
    _two_step_predict(model, f64)
    t = time.perf_counter() - t0
    rows.append(Row(rows[0].section, "previous predict: validation + (XV + b)U", t, t / rows[0].seconds,
                    rows[0].method, float("nan"), None, 0.0, f"{n_frames / t:.3g} frames/s (one run)"))
    frames32 = f64.astype(np.float32)
    f64 = None  # free the float64 frames before timing the float32 ones
    rows += _batch_section(f"prediction, float32 frames, {head}", frames32, {
        "TRAL.predict(dtype=float32)": lambda: model.predict(frames32, dtype=f32),
        f"TRAL.predict(dtype=float32), {every}": lambda: threaded.predict(frames32, dtype=f32),
        "TRAL.predict_terrain(dtype=float32)": lambda: model.predict_terrain(frames32, dtype=f32),
        "TRAL.predict (float64 arithmetic, the default)": lambda: model.predict(frames32),
        "x @ W + b in float32 (no validation)": lambda: frames32 @ W32 + b32,
    }, repeats, traced=("TRAL.predict(dtype=float32)",))
    frames32 = None
    x = np.random.default_rng(2).standard_normal(d)
    one, x32 = x[None], x.astype(np.float32)
    k = 2000  # calls per timed run; the note adds the fastest of the runs (the least disturbed)
    entries = []
    for name, fn, note in [
        ("x @ W + b, one frame", lambda: x @ W + b, "no validation"),
        ("TRAL.predict, one frame (d,)", lambda: model.predict(x), "validation included"),
        ("TRAL.predict, one frame (1, d)", lambda: model.predict(one), "validation included"),
        ("TRAL.predict(dtype=float32), one float32 frame (d,)", lambda: model.predict(x32, dtype=f32),
         "validation included"),
        ("TRAL.predict_terrain, one frame (d,)", lambda: model.predict_terrain(x), "validation included"),
        ("previous predict, one frame (1, d)", lambda: _two_step_predict(model, one), ""),
    ]:
        runs = []
        for _ in range(7):
            t0 = time.perf_counter()
            for _ in range(k):
                fn()
            runs.append((time.perf_counter() - t0) / k)
        t = statistics.median(runs)
        entries.append((name, t, float("nan"), 0.0,
                        f"{t * 1e6:.3g} µs (fastest run {min(runs) * 1e6:.3g} µs){'; ' + note if note else ''}"))
    return rows + _finish(f"prediction, one frame, d = {d}{label}, r = 2", entries, "x @ W + b, one frame")


def machine() -> str:
    try:
        import os

        cpus = os.cpu_count()
    except Exception:  # pragma: no cover
        cpus = None
    return (f"{platform.processor() or platform.machine()}, {cpus} logical CPUs, {platform.system()} "
            f"{platform.release()}, Python {platform.python_version()}, numpy {np.__version__}; "
            "BLAS limited to 1 thread")


SECTIONS = ("eq3", "tral", "scaling", "path", "predict")


def run(quick: bool, repeats: int | None = None, only: tuple[str, ...] | None = None) -> list[Row]:
    """The whole plan, or the sections named in ``only`` (of :data:`SECTIONS`), in plan order."""
    from threadpoolctl import threadpool_limits
    from tqdm import tqdm

    reps = repeats or (1 if quick else 3)
    plan: list[tuple[str, Callable[[], list[Row]]]]
    if quick:
        plan = [
            # Seconds, not minutes: the test suite runs this (tests/test_bench.py).
            ("eq3", lambda: bench_eq3(400, reps, slow=False, peers=False, shrink=4)),
            ("tral", lambda: bench_tral(300, 3, reps, slow=False)),
            ("scaling", lambda: bench_scaling([500, 2000], 3, 500, memmap_ns=(3000,))),
            ("path", lambda: bench_path(300, 3, 3, time_limit=5.0)),
            ("predict", lambda: bench_predict((3,) * 10, 20_000, reps)),
        ]
    else:
        plan = [
            ("eq3", lambda: bench_eq3(4000, reps, slow=True)),
            ("tral", lambda: bench_tral(4000, 100, reps, slow=True)),  # mm runs once (its time limit)
            ("scaling", lambda: bench_scaling([4000, 40_000, 400_000], 50, 65_536, memmap_ns=(4_000_000,))),
            ("path", lambda: bench_path(4000, 20, 20, time_limit=120.0)),
            ("predict", lambda: bench_predict((50,) * 10, 1_000_000, reps)
             + bench_predict(PAPER_MODALITIES, 1_000_000, reps, " (the paper's ten modalities)")),
        ]
    if only is not None:
        unknown = sorted(set(only) - set(SECTIONS))
        if unknown:
            raise DataError(f"unknown bench section(s) {unknown}; choose from {list(SECTIONS)}")
        plan = [(name, job) for name, job in plan if name in only]
    rows: list[Row] = []
    with threadpool_limits(limits=1, user_api="blas"):
        for _, job in tqdm(plan, desc="bench", unit="section"):
            rows += job()
    return rows


def to_csv(rows: list[Row]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["section", "method", "seconds", "ratio", "ratio_to", "objective", "agrees", "peak_mb", "note"])
    for r in rows:
        w.writerow([r.section, r.method, f"{r.seconds:.6g}", f"{r.ratio:.4g}", r.ratio_to, f"{r.objective:.15g}",
                    r.agrees, f"{r.peak_mb:.1f}", r.note])
    return buf.getvalue()


def to_markdown(rows: list[Row], header: str) -> str:
    out = [header, ""]
    section = None
    for r in rows:
        if r.section != section:
            section = r.section
            out += ["", f"### {section}", "", "| method | time [s] | ratio | to | F | same F | peak MB | note |",
                    "|---|---|---|---|---|---|---|---|"]
        t = "—" if not np.isfinite(r.seconds) else f"{r.seconds:.4g}"
        ratio = "—" if not np.isfinite(r.ratio) else f"{r.ratio:.3g}×"
        f = "" if not np.isfinite(r.objective) else f"{r.objective:.10g}"
        agrees = "" if r.agrees is None else ("yes" if r.agrees else "**no**")
        out.append(f"| {r.method} | {t} | {ratio} | {r.ratio_to} | {f} | {agrees} | {r.peak_mb:.1f} | {r.note} |")
    return "\n".join(out) + "\n"


def manifest(quick: bool) -> dict:
    """Package versions, parameters, seed and git revision (when available) of a bench run."""
    versions = provenance.versions(("numpy", "scipy", "cvxpy", "clarabel", "scs", "skglm", "celer", "threadpoolctl"))
    rev = provenance.git_revision()
    return {"quick": quick, "seed": 0, "agree_rtol": AGREE_RTOL, "machine": machine(), "versions": versions,
            "git_revision": rev, "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def write(rows: list[Row], out_dir: Path, quick: bool) -> tuple[Path, Path]:
    import json

    atomic_write(out_dir / "bench_manifest.json", lambda fh: json.dump(manifest(quick), fh, indent=2), binary=False)
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    header = (f"# convexterrain bench{' --quick' if quick else ''}\n\nMachine: {machine()}. Run {stamp}. Figures are "
              "medians of repeated runs in one process; ratios are measured in the same run. The machine may be "
              "shared: absolute times vary, ratios much less.")
    csv_path = atomic_write(out_dir / "bench.csv", lambda fh: fh.write(to_csv(rows)), binary=False)
    md_path = atomic_write(out_dir / "BENCHMARKS.md", lambda fh: fh.write(to_markdown(rows, header)), binary=False)
    return csv_path, md_path
