"""Mission throughput: one 95-minute orbit at 10 s steps, one DSS, albedo on (issue 12's target:
570 steps in ≤ 5 minutes on 2 cores).

    python benchmarks/bench_mission.py [--steps 570] [--sensor zenith] [--rays 20000]
                                       [--albedo-rays 20000] [--optics auto] [--workers N]

Runs ``sunsim mission run suparco-three-dss`` restricted to one sensor, from an empty output,
as the CLI does (bench calibration, flight estimate, albedo from the TOMS map), and prints the
wall time of each phase: the orbit geometry, the bench calibration and the rendered blocks.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("DRJIT_CACHE_DIR", str(Path(__file__).resolve().parents[1] /
                                             ".drjit-cache"))

TARGET_S = 300.0


def main() -> None:
    import numpy as np

    from sunsim.description.mission import load_mission, parse_mission
    from sunsim.experiments import mission as mission_run

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=570)
    parser.add_argument("--sensor", default="zenith")
    parser.add_argument("--rays", type=int, default=20_000)
    parser.add_argument("--albedo-rays", type=int, default=20_000)
    parser.add_argument("--optics", default="auto")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--keep", type=Path, default=None,
                        help="also copy the dataset here (default: a temporary folder only)")
    args = parser.parse_args()

    m, base = load_mission("suparco-three-dss")
    data = m.model_dump(mode="json", exclude_none=True)
    data["sensors"] = [s for s in data["sensors"] if s["name"] == args.sensor]
    data.pop("orbits", None)
    data["duration_s"] = args.steps * data["step_s"]
    data["render"].update(rays=args.rays, albedo_rays=args.albedo_rays, optics=args.optics)
    start = time.perf_counter()
    plan = mission_run.plan_mission(parse_mission(data), base)
    t_plan = time.perf_counter() - start

    phases = {"calibration": 0.0}
    real = mission_run.calibrations

    def timed(p):
        t0 = time.perf_counter()
        out = real(p)
        phases["calibration"] = time.perf_counter() - t0
        return out

    mission_run.calibrations = timed
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        ds = mission_run.run_mission(plan, Path(tmp) / "bench.nc", workers=args.workers)
        t_run = time.perf_counter() - t0
        if args.keep is not None:
            ds.to_netcdf(args.keep)
    total = t_plan + t_run
    steps = plan.geometry.t_s.size
    blocks = t_run - phases["calibration"]
    lit = int((ds["sun_in_fov"].values[:, 0] & (ds["sun_visible_fraction"].values > 0)).sum())
    print(f"{steps} steps of sensor {args.sensor} ({lit} with the Sun in the field), "
          f"{args.rays:,} sun + {args.albedo_rays:,} Earth rays a step; direct optics "
          f"{ds.attrs['direct_optics']}")
    print(f"geometry {t_plan:.1f} s, bench calibration {phases['calibration']:.1f} s, blocks "
          f"{blocks:.1f} s ({blocks / steps * 1e3:.0f} ms a step)")
    verdict = "MET" if total <= TARGET_S else "NOT MET"
    print(f"total {total:.1f} s = {total / 60:.2f} min (target <= {TARGET_S / 60:.0f} min: "
          f"{verdict}); cores: {os.cpu_count()}; workers: {args.workers or 'in-process'}")
    seen = ds["sun_in_fov"].values[:, 0].astype(bool) & (ds["shadow"].values == 0)
    err = ds["error_deg"].values[:, 0][seen]
    err = err[np.isfinite(err)]
    if err.size:
        print(f"angle error over the {err.size} valid steps with the Sun in the field: 3 x RMS "
              f"{mission_run.three_sigma(err):.3f} deg, max {err.max():.3f} deg; "
              f"{int(ds['false_valid'].values.sum())} false reports (a sun vector with the Sun "
              "out of the field or eclipsed)")

if __name__ == "__main__":
    main()
