"""Fuzz every file loader of the package for longer than the test suite does.

Each loader of ``convexterrain.data.fuzz.TARGETS`` gets its valid file, a pickle, an empty
file and ``--cases`` mutated files (bit flips, overwritten / inserted / deleted runs,
truncations, random bytes, and for zip containers replaced, removed, pickled and damaged
members). A loader may load a file or refuse it with a ``DataError`` naming the file;
anything else is a crash. Exit status 1 if any loader crashed; the report lists the
counts and the first traceback of each kind of crash.

    python verification/fuzz_loaders.py [--cases 20000] [--seed 0] [--out verification/results/fuzz_loaders.json]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter

from tqdm import tqdm

from convexterrain.data.fuzz import TARGETS, check_loader, mutations, pickled_file
from convexterrain.provenance import versions
from convexterrain.verification.reports import write_json_atomic


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=20_000, help="mutated files per loader")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--only", default=None, help="comma-separated loader names (default: all)")
    p.add_argument("--out", default="verification/results/fuzz_loaders.json")
    a = p.parse_args(argv)
    targets = [t for t in TARGETS if a.only is None or t.name in a.only.split(",")]
    report = {"script": "verification/fuzz_loaders.py", "cases": a.cases, "seed": a.seed, "versions": versions(),
              "loaders": {}}
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for target in targets:
            loader, valid = target.load(), target.valid()
            counts: Counter = Counter()
            crashes: dict[str, str] = {}
            t0 = time.perf_counter()
            cases = [valid, pickled_file(), b""]
            stream = (*cases, *mutations(valid, a.cases, a.seed))
            for data in tqdm(stream, total=len(cases) + a.cases, desc=target.name, unit="file", file=sys.stderr):
                out = check_loader(loader, data, target.suffix, tmp)
                counts[out.kind] += 1
                if not out.ok:
                    crashes.setdefault(out.detail.strip().splitlines()[-1][:200], out.detail)
            ok &= not crashes
            report["loaders"][target.name] = {"loader": target.loader, "outcomes": dict(counts),
                                              "seconds": round(time.perf_counter() - t0, 2), "crashes": crashes}
            print(f"{target.name:10s} {dict(counts)}  {len(crashes)} kind(s) of crash")
    report["ok"] = ok
    write_json_atomic(a.out, report)
    print(f"wrote {a.out}; {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
