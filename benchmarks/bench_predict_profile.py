"""Where batch prediction's time goes: each stage of ``TRAL.predict`` alone, as a ratio to the
read bound (``frames.sum()``, one plain numpy pass over the same frames), all run in turn in
one process with one BLAS thread so that every ratio saw the same load.

    python benchmarks/bench_predict_profile.py [--n 1000000] [--d 500] [--repeats 5]

Stages (float64 and float32 frames): the products alone at the block size ``predict`` uses
(into the chunk buffer), the loop without the products (slicing: Python overhead per block),
the per-block widening / narrowing copy, the per-chunk bias + finite check + copy into the
result, the terrain argmax, and ``predict`` itself.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np
from threadpoolctl import threadpool_limits

import convexterrain.estimators as est_module
from convexterrain.data.synthetic import make_tral_instance
from convexterrain.estimators import TRAL, ExistenceWarning


def _steps(m: int, d: int, itemsize: int) -> tuple[int, int]:
    """(block rows, chunk rows) as ``_apply_blocks`` chooses them."""
    step = max(1, min(est_module.PREDICT_BLOCK_BYTES // (itemsize * d), est_module.PREDICT_BLOCK_OUTPUTS // m,
                      10**6 // (m * d)))
    return step, step * max(1, est_module.PREDICT_CHUNK_ROWS // step)


def stages(model: TRAL, X: np.ndarray, dtype: type) -> dict[str, object]:
    ro = model._readout()
    parts = ro._single() if dtype == np.float32 else ro.parts
    W, b, keep = parts["controls"]
    Ws, bs, keep_s = parts["terrain"]
    n, d = X.shape
    step, chunk = _steps(W.shape[0], d, W.itemsize)
    buf = np.empty((W.shape[0], chunk), dtype=W.dtype)
    bufs = np.random.default_rng(0).standard_normal((Ws.shape[0], chunk)).astype(W.dtype)
    conv = np.empty((step, d), dtype=W.dtype)
    result = np.empty((n, W.shape[0] - 1), dtype=W.dtype)
    labels = np.empty(n, dtype=np.intp)

    def products():
        for a in range(0, n, chunk):
            for j in range(0, min(chunk, n - a), step):
                block = X[a + j : a + j + step] if X.dtype == W.dtype else conv[: len(X[a + j : a + j + step])]
                np.matmul(W, block.T, out=buf[:, j : j + len(block)])

    def loop_only():
        for a in range(0, n, chunk):
            for j in range(0, min(chunk, n - a), step):
                X[a + j : a + j + step]
                buf[:, j : j + step]

    def convert():
        for a in range(0, n, step):
            block = X[a : a + step]
            np.copyto(conv[: len(block)], block)

    def finish():
        for a in range(0, n, chunk):
            rows = min(chunk, n - a)
            out = buf[:, :rows]
            out += b[:, None]
            np.isfinite(out).all()
            np.copyto(result[a : a + rows], out[keep].T)

    def argmax():
        for a in range(0, n, chunk):
            rows = min(chunk, n - a)
            est_module._first_argmax(bufs[keep_s, :rows], labels[a : a + rows])

    out = {"read bound: frames.sum()": X.sum, f"products alone ({step}-row blocks, from cache if converted)": products,
           "loop without the products": loop_only}
    if X.dtype != W.dtype:
        out[f"{X.dtype} -> {W.dtype} copy per block"] = convert
    out.update({"bias + finite check + copy, per chunk": finish, "terrain argmax, per chunk": argmax,
                "TRAL.predict": lambda: model.predict(X, dtype=dtype),
                "TRAL.predict_terrain": lambda: model.predict_terrain(X, dtype=dtype)})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--d", type=int, default=500, help="features, in 10 modalities of d / 10")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    ds = make_tral_instance(n=2000, modality_sizes=(args.d // 10,) * 10, n_classes=5, n_controls=2,
                            n_informative=4, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExistenceWarning)
        model = TRAL(solver="fast", tol=1e-6).fit(ds.X, ds.Y, ds.terrain, ds.modality_sizes)
    X64 = np.random.default_rng(1).standard_normal((args.n, ds.X.shape[1]))
    cases = [("float64 frames, float64 arithmetic", X64, np.float64)]
    X32 = X64.astype(np.float32)
    del X64
    cases += [("float32 frames, float64 arithmetic (default)", X32, np.float64),
              ("float32 frames, float32 arithmetic", X32, np.float32)]
    with threadpool_limits(limits=1, user_api="blas"):
        for title, X, dtype in cases:
            fns = stages(model, X, dtype)
            times: dict[str, list[float]] = {k: [] for k in fns}
            for _ in range(args.repeats):
                for k, fn in fns.items():
                    t0 = time.perf_counter()
                    fn()
                    times[k].append(time.perf_counter() - t0)
            ref = statistics.median(times["read bound: frames.sum()"])
            print(f"\n{title}, n = {args.n}, d = {X.shape[1]} (median of {args.repeats})")
            for k, ts in times.items():
                t = statistics.median(ts)
                print(f"  {k:<60} {t:8.4f} s  {t / ref:5.2f}x the read bound")


if __name__ == "__main__":
    main()
