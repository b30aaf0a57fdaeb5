"""How many evaluations TPE (``sunsim optimize``) needs to come within 1 % of the optimum,
against the grid study that finds the same optimum, on a synthetic objective (no rendering).

    python benchmarks/optimize_vs_grid.py [--budget 120] [--seeds 3]

The objective is the test's: 3σ = (h − 4.2)² + 0.05 + 10 (w − 0.05)² (deg) over
h = mask.height ∈ [2, 8] mm and, in the 2-D case, w = mask.openings[*].width ∈ [0.02, 0.15] mm;
optimum 0.05° at (4.2, 0.05). Each TPE run goes through :func:`run_search` (SQLite storage,
point store, ask-and-tell) with the synthetic evaluator; the count is the first trial whose
best-so-far is within 1 % of the optimum. The grid is the coarsest uniform N-per-axis grid over
the same box whose best point is within 1 % (N^d evaluations; it depends on how the grid happens
to fall on the optimum), and the grid that is within 1 % wherever the optimum lies.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("DRJIT_CACHE_DIR", str(Path(__file__).resolve().parents[1] /
                                             ".drjit-cache"))

BOX = {"mask.height": (2.0, 8.0), "mask.openings[*].width": (0.02, 0.15)}
OPTIMUM = 0.05
TARGET = 1.01 * OPTIMUM


def objective(h: np.ndarray, w: np.ndarray) -> np.ndarray:
    return (h - 4.2) ** 2 + 0.05 + 10.0 * (w - 0.05) ** 2


def synthetic_point(scene_toml, point, options, threads=None):
    """A point dataset shaped like a study point's, with the synthetic 3σ (as the unit test)."""
    import xarray as xr

    h = float(point["mask.height"])
    w = float(point.get("mask.openings[*].width", 0.05))
    sigma = float(objective(np.array(h), np.array(w)))
    return xr.Dataset({"three_sigma_deg": (("algorithm",), [sigma, sigma + 0.1]),
                       "covers_requirement": ((), np.int8(1))},
                      coords={"algorithm": ["a", "b"]})


def grid_evaluations(dims: int, limit: int = 2000) -> int:
    """N^d for the smallest N whose uniform grid's best point is within the target."""
    for n in range(2, limit):
        h = np.linspace(*BOX["mask.height"], n)
        w = np.linspace(*BOX["mask.openings[*].width"], n) if dims == 2 else np.array([0.05])
        hh, ww = np.meshgrid(h, w)
        if objective(hh, ww).min() <= TARGET:
            return n**dims
    raise RuntimeError("no grid found")


def guaranteed_grid_evaluations(dims: int) -> int:
    """N^d for the smallest N that is within the target wherever the optimum lies in the box
    (half a spacing off on every axis: the grid cannot know where the optimum is)."""
    span_h = np.diff(BOX["mask.height"])[0]
    span_w = np.diff(BOX["mask.openings[*].width"])[0]
    for n in range(2, 100_000):
        worst = (span_h / (n - 1) / 2) ** 2 + (10.0 * (span_w / (n - 1) / 2) ** 2
                                                if dims == 2 else 0.0)
        if OPTIMUM + worst <= TARGET:
            return n**dims
    raise RuntimeError("no grid found")


def tpe_evaluations(dims: int, budget: int, seed: int) -> tuple[int | None, float, float]:
    """(first trial within the target or None, best objective, wall seconds)."""
    from sunsim.description import presets
    from sunsim.experiments.optimize import run_search
    from sunsim.experiments.optimize_spec import OptimizeSettings, Range
    from sunsim.experiments.study_spec import StudyOptions

    ranges = tuple(Range(p, *BOX[p]) for p in list(BOX)[:dims])
    settings = OptimizeSettings(ranges=ranges, trials=budget, top=1, options=StudyOptions(
        rays=1000, grid=5, repeats=1, albedo_rays=0, seed=seed, requirement_fov_deg=30.0))
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        result = run_search(presets.load("suparco-dss"), settings, Path(tmp) / "o.nc",
                            evaluate=synthetic_point)
        wall = time.perf_counter() - start
    trials = sorted(result.trials, key=lambda t: t.number)
    best = np.fmin.accumulate([t.objective_deg if t.feasible else np.inf for t in trials])
    hit = np.nonzero(best <= TARGET)[0]
    return (int(hit[0]) + 1 if hit.size else None), float(best[-1]), wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--budget", type=int, default=120)
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    for dims in (1, 2):
        grid = grid_evaluations(dims)
        sure = guaranteed_grid_evaluations(dims)
        counts = []
        for seed in range(args.seeds):
            n, best, wall = tpe_evaluations(dims, args.budget, seed)
            counts.append(n)
            print(f"{dims}-D seed {seed}: TPE within 1 % after "
                  f"{n if n is not None else f'> {args.budget}'} trials (best {best:.5f}°, "
                  f"{wall:.1f} s for {args.budget} trials)", flush=True)
        reached = [c for c in counts if c is not None]
        median = f"{np.median(reached):.0f}" if len(reached) == len(counts) else "not all reached"
        print(f"{dims}-D: grid {grid} evaluations (the coarsest grid that happens to land "
              f"within 1 %), {sure} to be sure wherever the optimum lies; TPE median {median} "
              f"(per seed {counts}), budget {args.budget}", flush=True)


if __name__ == "__main__":
    main()
