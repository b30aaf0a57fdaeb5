"""Renderer benchmark (issues 3 and 15): the Dr.Jit light tracer against its targets, one run.

``suparco-dss``, Sun at α = 20°, β = 0°, full physics (default settings, ``max_depth = 8``).
Measured side by side in interleaved rounds, best round kept:

a. the renderer's rays/s (compile time subtracted);
b. its time per counted segment against raw ``ray_intersect``/``ray_test`` on the very rays it
   traced (an instrumented run counts them, :mod:`render_probes`): target ≥ 50 %;
c. its rays/s against the plain NumPy slit tracer (:mod:`numpy_tracers`): target ≥ 1.5×, with
   a cross-check of the direct power on a plain scene (no filter, thin mask);
d. the time for each array's integrated stray power to reach 5 % relative error; with
   ``--baseline-tree DIR`` (a pristine copy of an older tree) the same figure from that tree's
   tracer, in a child process between the rounds: target ≥ 3× faster, power unchanged;
e. peak RSS of a render in a child process at 10⁷ and 10⁸ rays: target ≤ 2 GB;
f. compiles: a 181-direction sweep in one call compiles at most one kernel, and a second
   sweep (new suns, new seed) none (Dr.Jit kernel history).

Kernels compile into a fresh temporary cache (real compile times) unless ``--warm-cache``.

Run: ``python benchmarks/bench_render.py --json /tmp/bench.json`` (about 4 min on 2 cores;
``benchmarks/RESULTS.md`` gives the command with the baseline tree); ``--quick`` for a smoke
run (about 1 min).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np
from numpy_tracers import NumpySlitTracer, PlainSlitTracer, absorptance_table
from render_probes import (
    RawBench,
    compiles_of,
    count_segments,
    detector_slices,
    stray_batches,
    stray_figure,
    sun_tuple,
    timed_render,
)

PRESET = "suparco-dss"
ALPHA_DEG = 20.0
TARGETS = {"segment_fraction": 0.5, "plain_ratio": 1.5, "stray_speedup": 3.0,
           "rss_mb": 2048.0}
HERE = os.path.dirname(os.path.abspath(__file__))


def build(desc=None):
    from sunsim.description import presets
    from sunsim.geometry.mitsuba_scene import build_scene
    from sunsim.transport.tracer import LightTracer

    desc = desc or presets.load(PRESET)
    built = build_scene(desc)
    return desc, built, LightTracer(built)


def settings(rays: int, seed: int, **kw):
    from sunsim.transport.settings import RenderSettings

    return RenderSettings(rays=rays, seed=seed, max_depth=8, **kw)


def best_render(tracer, case, rays: int, seed: int) -> dict[str, float]:
    """One timed full-physics render: its compile-free wall time and recompiles."""
    _, wall, stats = timed_render(tracer, [case], settings(rays, seed))
    return {"wall_s": wall - stats["backend_ms"] / 1e3, "gross_s": wall,
            "compiled": stats["compiled"], "hashes": stats["hash_set"]}


# ---------------------------------------------------------------------- child processes
def child(args) -> int:
    """Child modes: ``rss`` (one render, peak RSS) and ``baseline`` (rays/s and the stray
    budget of whatever ``sunsim`` this interpreter imports). Prints one JSON line."""
    import sunsim
    from sunsim.transport.tracer import Case

    desc, _, tracer = build()
    case = Case(sun=sun_tuple(ALPHA_DEG))
    tracer.render([case], settings(1 << 16, 1))
    out: dict[str, Any] = {"sunsim": os.path.dirname(sunsim.__file__)}
    if args.child == "rss":
        t0 = time.perf_counter()
        tracer.render([case], settings(args.child_rays, 2))
        out.update(rays=args.child_rays, wall_s=time.perf_counter() - t0,
                   rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    else:
        out["render"] = best_render(tracer, case, args.rays, args.seed + 40)
        out["stray"] = stray_batches(tracer, desc, case.sun, args.stray_rays, args.batches,
                                     args.seed + 50 + args.child_round)
    print(json.dumps(out, default=float))
    return 0


def run_child(mode: str, args, extra: list[str], pythonpath: str | None = None
              ) -> dict[str, Any]:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, os.path.join(HERE, "bench_render.py"), "--child", mode,
           "--rays", str(args.rays), "--stray-rays", str(args.stray_rays),
           "--batches", str(args.batches), "--seed", str(args.seed), *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd="/", check=False)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:]
        return {"error": f"child {mode} failed: {tail}"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------------------------ run
def run(args) -> dict[str, Any]:
    from sunsim.transport.tracer import Case

    t_start = time.perf_counter()
    res: dict[str, Any] = {"cpu_count": os.cpu_count(), "load_start": os.getloadavg(),
                           "preset": PRESET, "alpha_deg": ALPHA_DEG, "quick": args.quick}
    desc, built, tracer = build()
    sun = sun_tuple(ALPHA_DEG)
    case = Case(sun=sun)
    res["first_call"] = best_render(tracer, case, 1 << 16, 0)
    res["second_call"] = best_render(tracer, case, args.rays, 0)  # a larger launch
    counter, why = count_segments(built, case, args.segment_rays, args.seed + 7)
    raw = RawBench(built.scene, counter) if counter else None
    seg_count = ({k: counter.count(k) for k in ("intersect", "test")} if counter else {})
    del counter
    plain = PlainSlitTracer(desc)
    plain.trace(sun, 1 << 16, seed=0)
    try:
        fuller = NumpySlitTracer(desc)
        fuller.trace(sun, 1 << 16, seed=0)
    except Exception as exc:
        fuller, res["fuller_numpy_error"] = None, f"{type(exc).__name__}: {exc}"
    renders, t_plain, t_fuller, baseline = [], math.inf, math.inf, []
    strays = []
    for k in range(args.rounds):
        renders.append(best_render(tracer, case, args.rays, args.seed + 1 + k))
        if raw:
            raw.once()
        t0 = time.perf_counter()
        plain.trace(sun, args.rays, seed=args.seed + 3 + k)
        t_plain = min(t_plain, time.perf_counter() - t0)
        if fuller is not None:
            t0 = time.perf_counter()
            fuller.trace(sun, args.numpy_rays, seed=args.seed + 5 + k)
            t_fuller = min(t_fuller, time.perf_counter() - t0)
        if k < args.stray_rounds:
            strays.append(stray_batches(tracer, desc, sun, args.stray_rays, args.batches,
                                        args.seed + 50 + k))
            if args.baseline_tree:
                baseline.append(run_child("baseline", args, ["--child-round", str(k)],
                                          args.baseline_tree))
    best = min(renders, key=lambda r: r["wall_s"])
    rps = args.rays / best["wall_s"]
    res["renderer"] = {
        "rays": args.rays, "rounds": args.rounds, "walls_s": [r["wall_s"] for r in renders],
        "rays_per_s": rps, "recompiles_in_timed_calls": sum(r["compiled"] for r in renders),
        "distinct_kernels_in_timed_calls": len({h for r in renders for h in r["hashes"]})}
    res["segments"] = {"status": why}
    if raw:
        n_seg = seg_count["intersect"] + seg_count["test"]
        per_ray = n_seg / args.segment_rays
        raw_per_s = 1.0 / raw.seconds_per_segment()
        res["segments"].update({
            "instrumented_rays": args.segment_rays, **seg_count, "per_ray": per_ray,
            "renderer_segments_per_s": rps * per_ray, "raw_per_s": raw_per_s,
            "raw_intersect_per_s": 1.0 / raw.best["full"],
            "raw_test_per_s": 1.0 / raw.best["test"] if seg_count["test"] else 0.0,
            "fraction_of_raw": rps * per_ray / raw_per_s})
    res["plain_numpy"] = {"rays": args.rays, "wall_s": t_plain,
                          "rays_per_s": args.rays / t_plain,
                          "renderer_ratio": rps / (args.rays / t_plain)}
    if fuller is not None:
        res["fuller_numpy"] = {"rays": args.numpy_rays, "wall_s": t_fuller,
                               "rays_per_s": args.numpy_rays / t_fuller,
                               "renderer_ratio": rps * t_fuller / args.numpy_rays}
    res["stray"] = stray_figure(strays)
    res["stray_baseline"] = summarise_baseline(baseline, res["stray"], args.rays)
    res["crosscheck"] = crosscheck(desc, sun, args)
    res["sweep"] = sweep(tracer, args)
    res["sweep"]["scene_compiles"] = compiles_of(tracer)
    res["rss"] = [run_child("rss", args, ["--child-rays", str(n)]) for n in args.rss_rays]
    res["total_wall_s"] = time.perf_counter() - t_start
    res["cpu_s"] = resource.getrusage(resource.RUSAGE_SELF).ru_utime
    res["load_end"] = os.getloadavg()
    if args.stock:
        from stock_route import bench_stock

        res["stock"] = bench_stock(desc, sun, args)
    return res


def summarise_baseline(children: list[dict[str, Any]], now: dict[str, Any], rays: int
                       ) -> dict[str, Any]:
    """The baseline tree's best stray budget and rays/s, and today's power against it (z)."""
    ok = [c for c in children if "error" not in c]
    if not ok:
        return {"status": children[0]["error"] if children else "no --baseline-tree given"}
    stray = stray_figure([c["stray"] for c in ok])
    z = {a["label"]: (a["stray_w"] - b["stray_w"]) / math.hypot(a["stray_se_w"], b["stray_se_w"])
         for a, b in zip(now["arrays"], stray["arrays"], strict=True)}
    return {"status": "measured", "sunsim": ok[0]["sunsim"], "stray": stray,
            "rays_per_s": rays / min(c["render"]["wall_s"] for c in ok),
            "speedup": stray["seconds_to_target"] / now["seconds_to_target"],
            # rays, not seconds: free of the machine's load, only the estimates' own noise
            "rays_ratio": max(a["rays_to_target"] for a in stray["arrays"])
            / max(a["rays_to_target"] for a in now["arrays"]),
            "stray_power_z": z}


def crosscheck(desc, sun, args) -> dict[str, Any]:
    """Renderer direct power against the plain NumPy tracer on the scene both model: no filter,
    a 0.1 µm foil. The tracer tallies absorbed power, the NumPy tracer incident power: the
    silicon's absorptance at the Sun's incidence converts (the disk's 0.27° spread in angle
    changes it by < 10⁻⁴)."""
    from sunsim.transport.tracer import Case

    plain_desc = desc.with_updates({"filter": None, "mask.thickness": 1e-4})
    _, _, tracer = build(plain_desc)
    tally = tracer.render([Case(sun=sun)], settings(args.rays, args.seed + 70))
    p_np, e_np = PlainSlitTracer(plain_desc).trace(sun, args.rays, seed=args.seed + 71)
    err = tally.stderr()
    out = []
    for det, sl in zip(plain_desc.detector, detector_slices(plain_desc), strict=True):
        absorb = float(absorptance_table(plain_desc.material(det.material),
                                         np.array([sun[2]]))[0])
        r, re = float(tally.power[0, 0, sl].sum()), float(np.sqrt((err[0, 0, sl] ** 2).sum()))
        n, ne = absorb * float(p_np[sl].sum()), absorb * float(np.sqrt((e_np[sl] ** 2).sum()))
        out.append({"label": det.label, "renderer_w": r, "renderer_se_w": re, "numpy_w": n,
                    "numpy_se_w": ne, "ratio": r / n, "z": (r - n) / math.hypot(re, ne),
                    "peak_px": [int(np.argmax(tally.power[0, 0, sl])), int(np.argmax(p_np[sl]))]})
    return {"arrays": out, "absorptance": absorb}


def sweep(tracer, args) -> dict[str, Any]:
    """A calibration sweep in one call, then a second one (new suns, new seed)."""
    from sunsim.transport.tracer import Case

    alphas = np.linspace(-45.0, 45.0, args.cases)
    out = {"cases": args.cases, "rays_per_case": args.sweep_rays}
    for name, shift, seed, count in (("first", 0.0, 100, args.cases),
                                     ("second", 0.25, 200, args.cases),
                                     ("third", 0.1, 300, args.cases // 2 + 7)):
        cases = [Case(sun=sun_tuple(a + shift)) for a in alphas[:count]]
        _, wall, st = timed_render(tracer, cases, settings(args.sweep_rays, args.seed + seed))
        out[name] = {"cases": count, "wall_s": wall, "kernels": st["kernels"],
                     "compiled": st["compiled"], "distinct": st["hashes"],
                     "backend_ms": st["backend_ms"]}
    return out


# ------------------------------------------------------------------------------- driver
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small sizes everywhere (smoke run)")
    p.add_argument("--rays", type=int, default=None,
                   help="rays per timed render and plain-NumPy call (default 2^22, quick 2^19)")
    p.add_argument("--rounds", type=int, default=None,
                   help="interleaved rounds, best kept (default 3, quick 2)")
    p.add_argument("--cases", type=int, default=None,
                   help="sweep directions, alpha evenly from -45 to 45 deg (default 181)")
    p.add_argument("--baseline-tree", default=None,
                   help="a pristine older tree (e.g. from `git archive`) whose tracer gives "
                        "the stray baseline, in a child process between the rounds")
    p.add_argument("--baseline-json", default=None,
                   help="an earlier run's JSON (e.g. benchmarks/baseline-issue15.json, the "
                        "tracer before issue 15): its stray-to-5 %% time is printed beside "
                        "today's")
    p.add_argument("--stock", action="store_true",
                   help="also time Mitsuba's stock path integrator (issue 3's comparison)")
    p.add_argument("--warm-cache", action="store_true",
                   help="use $DRJIT_CACHE_DIR instead of a fresh temporary kernel cache")
    p.add_argument("--seed", type=int, default=1, help="base seed of every render")
    p.add_argument("--json", default=None, help="also write every figure to this JSON file")
    p.add_argument("--child", choices=("rss", "baseline"), default=None, help=argparse.SUPPRESS)
    p.add_argument("--child-rays", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("--child-round", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("--stray-rays", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--batches", type=int, default=32, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    q = args.quick
    args.rays = args.rays or (1 << 19 if q else 1 << 22)
    args.rounds = args.rounds or (2 if q else 3)
    args.stray_rounds = 1 if q else args.rounds
    args.cases = args.cases or (19 if q else 181)
    args.segment_rays = 1 << 16 if q else 1 << 20
    args.numpy_rays = 1 << 18 if q else 1 << 21
    args.stray_rays = args.stray_rays or (1 << 13 if q else 1 << 17)  # per batch, 32 batches
    args.sweep_rays = 1 << 14 if q else 1 << 17
    args.rss_rays = (10**6, 10**7) if q else (10**7, 10**8)
    args.stock_rays, args.stock_spp, args.stock_repeats = (
        (1 << 20, 256, 4) if q else (1 << 22, 1024, 6))
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.child:
        return child(args)
    tmp_cache = None
    if not args.warm_cache:
        tmp_cache = tempfile.mkdtemp(prefix="drjit-bench-")
        os.environ["DRJIT_CACHE_DIR"] = tmp_cache  # read when sunsim first loads mitsuba
    try:
        res = run(args)
    finally:
        if tmp_cache:
            shutil.rmtree(tmp_cache, ignore_errors=True)
    res["tracer_state"] = tracer_state()
    command = "python benchmarks/bench_render.py " + " ".join(
        argv if argv is not None else sys.argv[1:])
    res["command"] = command
    from render_report import print_report, saved_stray_seconds

    print_report(res, TARGETS, saved_stray_seconds(args.baseline_json), command)
    print(f"\ntracer state: {res['tracer_state']}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(res, fh, indent=2, default=float)
    return 0


def tracer_state() -> str:
    """``git log -1`` and ``git diff --stat sunsim/transport`` of the measured tree."""
    import sunsim

    root = os.path.dirname(HERE)
    pkg = os.path.dirname(os.path.abspath(sunsim.__file__))
    if os.path.dirname(pkg) != root:
        return f"sunsim imported from {pkg}, not this checkout"
    try:
        head = subprocess.run(["git", "-C", root, "log", "-1", "--format=%h %s"],
                              capture_output=True, text=True, check=False).stdout.strip()
        diff = subprocess.run(["git", "-C", root, "diff", "--stat", "sunsim/transport"],
                              capture_output=True, text=True, check=False).stdout.strip()
    except OSError:
        return "unknown (no git)"
    changes = diff.splitlines()[-1].strip() if diff else "none"
    return f"HEAD {head[:60]}; uncommitted sunsim/transport: {changes}"


if __name__ == "__main__":
    sys.exit(main())
