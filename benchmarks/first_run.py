"""First run of the main job on a fresh install: ``cdpr reproduce paper`` with an empty numba cache.

Times the command in a fresh process with an empty ``NUMBA_CACHE_DIR`` (so every kernel it
uses is compiled, as on a new machine), then once more with the cache filled.  With
``--ref REV`` it times a git revision of this repository the same way in the same run
(its ``src/`` exported into a temporary folder), so the two can be compared:

    python benchmarks/first_run.py --ref HEAD~5
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def time_reproduction(src: Path, cache: Path, out: Path) -> float:
    """Wall time (s) of ``python -m cdpr reproduce paper`` importing cdpr from ``src``."""
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache))
    env.pop("NUMBA_OPT", None)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "cdpr", "reproduce", "paper", "--out", str(out)],
                          env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"reproduction from {src} failed:\n{proc.stderr[-2000:]}")
    return dt


def export_revision(rev: str, into: Path) -> Path:
    """``src/`` of a git revision, unpacked under ``into``."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into / "src"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", help="also time this git revision (e.g. HEAD~5) for comparison")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        trees = [("working tree", ROOT / "src")]
        if args.ref:
            trees.insert(0, (args.ref, export_revision(args.ref, Path(tmp))))
        for label, src in trees:
            cache = Path(tempfile.mkdtemp(dir=tmp))
            first = time_reproduction(src, cache, Path(tmp) / "out")
            cached = time_reproduction(src, cache, Path(tmp) / "out")
            rows.append((label, first, cached))
            print(f"{label:>14s}: first run {first:6.1f} s, cached {cached:6.1f} s", flush=True)
    if len(rows) == 2:
        (_, f0, c0), (_, f1, c1) = rows
        print(f"first run: {f0:.1f} s -> {f1:.1f} s (x{f0 / f1:.2f}); "
              f"cached: {c0:.1f} s -> {c1:.1f} s (x{c0 / c1:.2f})")


if __name__ == "__main__":
    main()
