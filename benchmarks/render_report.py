"""The renderer benchmark's table: each issue-15 target with value, target and status."""

from __future__ import annotations

import json
from typing import Any


def status(ok: bool | None) -> str:
    return "–" if ok is None else ("MET" if ok else "NOT MET")


def saved_stray_seconds(path: str | None) -> float | None:
    """Today's stray figure from an earlier run's JSON (``--baseline-json``): either this
    script's output or the first-day baseline record (``{"stray": {...}}``)."""
    if not path:
        return None
    with open(path, encoding="utf-8") as fh:
        saved = json.load(fh)
    return float(saved["stray"]["seconds_to_target"])


def rows(res: dict[str, Any], targets: dict[str, float], saved_s: float | None
         ) -> list[tuple[str, str, str, str]]:
    out: list[tuple[str, str, str, str]] = []

    def row(name: str, value: str, target: str = "–", ok: bool | None = None) -> None:
        out.append((name, value, target, status(ok)))

    r, npy, st, base = res["renderer"], res["plain_numpy"], res["stray"], res["stray_baseline"]
    row(f"a. renderer rays/s, full physics (best of {r['rounds']}, compile-free)",
        f"{r['rays_per_s'] / 1e6:.2f} M/s ({r['rays']:.3g} rays)")
    if base["status"] == "measured":
        row("a. same, the baseline tree's tracer (child process, same run)",
            f"{base['rays_per_s'] / 1e6:.2f} M/s; now / baseline "
            f"{r['rays_per_s'] / base['rays_per_s']:.2f} x")
    row("a. recompiles during the timed single-case calls",
        f"{r['recompiles_in_timed_calls']} ({r['distinct_kernels_in_timed_calls']} distinct "
        "kernels)", "0", r["recompiles_in_timed_calls"] == 0)
    seg = res["segments"]
    if "fraction_of_raw" in seg:
        row("b. segments per ray (counted)",
            f"{seg['per_ray']:.3f} ({seg['intersect']} ray_intersect + {seg['test']} ray_test "
            f"lanes / {seg['instrumented_rays']} rays)")
        row("b. raw rate on the same recorded rays",
            f"{seg['raw_per_s'] / 1e6:.2f} M/s (intersect {seg['raw_intersect_per_s'] / 1e6:.2f},"
            f" test {seg['raw_test_per_s'] / 1e6:.2f} M/s)")
        row("b. renderer per counted segment / raw", f"{100 * seg['fraction_of_raw']:.1f} %",
            f">= {100 * targets['segment_fraction']:.0f} %",
            seg["fraction_of_raw"] >= targets["segment_fraction"])
    else:
        row("b. renderer per counted segment / raw", f"not measured: {seg['status']}",
            f">= {100 * targets['segment_fraction']:.0f} %")
    row("c. plain NumPy slit tracer rays/s (1 thread)", f"{npy['rays_per_s'] / 1e6:.2f} M/s")
    row("c. renderer / plain NumPy, per ray", f"{npy['renderer_ratio']:.2f} x",
        f">= {targets['plain_ratio']:g} x", npy["renderer_ratio"] >= targets["plain_ratio"])
    if "fuller_numpy" in res:
        f = res["fuller_numpy"]
        row("c. fuller NumPy tracer (issue 3) rays/s; renderer / it",
            f"{f['rays_per_s'] / 1e6:.2f} M/s; {f['renderer_ratio']:.2f} x")
    for a in res["crosscheck"]["arrays"]:
        row(f"c. cross-check, {a['label']} array: renderer / NumPy direct (plain scene)",
            f"{a['ratio']:.4f} (z = {a['z']:+.2f}); peak px {a['peak_px'][0]} / "
            f"{a['peak_px'][1]}", "|z| < 3", abs(a["z"]) < 3)
    for a in st["arrays"]:
        row(f"d. stray, {a['label']} array: power; time to "
            f"{100 * st['target_rel']:g} % (batch means)",
            f"{a['stray_w']:.3g} W +- {100 * a['rel_se']:.1f} % "
            f"({a['stray_w'] / a['direct_w']:.3f} of direct); {a['seconds_to_target']:.2f} s")
    unc = f" (+- {100 * st['seconds_rel_uncertainty']:.0f} %)"
    row(f"d. stray to {100 * st['target_rel']:g} %, worst array ({st['worst_array']})",
        f"{st['seconds_to_target']:.2f} s{unc}")
    if base["status"] == "measured":
        sb = base["stray"]
        speed = base["speedup"]
        row("d. same, baseline tree's tracer (child process, same run)",
            f"{sb['seconds_to_target']:.2f} s (+- {100 * sb['seconds_rel_uncertainty']:.0f} %)")
        row("d. stray speed-up over the baseline tree", f"{speed:.2f} x",
            f">= {targets['stray_speedup']:g} x", speed >= targets["stray_speedup"])
        if "rays_ratio" in base:
            row("d. rays to 5 % on the worst array, baseline tree / now (load-free)",
                f"{base['rays_ratio']:.1f} x")
        z = ", ".join(f"{k} z = {v:+.2f}" for k, v in base["stray_power_z"].items())
        row("d. stray power against the baseline tree's", z, "|z| < 3",
            all(abs(v) < 3 for v in base["stray_power_z"].values()))
    else:
        row("d. baseline tree", base["status"])
    if saved_s is not None:
        row("d. stray speed-up over the saved baseline JSON (another run, another load)",
            f"{saved_s / st['seconds_to_target']:.2f} x ({saved_s:.2f} s then)",
            f">= {targets['stray_speedup']:g} x")
    for rss in res["rss"]:
        if "error" in rss:
            row("e. peak RSS", rss["error"], f"<= {targets['rss_mb']:.0f} MB", False)
            continue
        row(f"e. peak RSS, {rss['rays']:.0e}-ray render (child process)",
            f"{rss['rss_mb']:.0f} MB in {rss['wall_s']:.1f} s",
            f"<= {targets['rss_mb']:.0f} MB", rss["rss_mb"] <= targets["rss_mb"])
    sw = res["sweep"]
    first, second = sw["first"], sw["second"]
    row(f"f. sweep, {sw['cases']} directions x {sw['rays_per_case']} rays in one call",
        f"{first['compiled']} compiled / {first['kernels']} launched ({first['distinct']} "
        f"distinct), {first['wall_s']:.1f} s")
    row("f. second sweep (new suns, new seed; the kernel-history test's case)",
        f"{second['compiled']} compiled / {second['kernels']} launched", "0",
        second["compiled"] == 0)
    third = sw["third"]
    row(f"f. third sweep ({third['cases']} cases: another padded case count)",
        f"{third['compiled']} compiled / {third['kernels']} launched", "0",
        third["compiled"] == 0)
    row("f. kernels compiled for the scene over the whole run",
        f"{sw['scene_compiles']} (first 2^16-ray call {res['first_call']['compiled']}, first "
        f"{res['renderer']['rays']:.3g}-ray call {res['second_call']['compiled']}, sweeps "
        f"{first['compiled']} + {second['compiled']} + {third['compiled']}, the rest in the "
        "32-case stray renders)", "1 per scene", sw["scene_compiles"] <= 1)
    if "stock" in res:
        s = res["stock"]
        row("stock path: time to 1 % peak noise, stock / renderer",
            f"{s['stock_t_eq'] / s['renderer_t_eq']:.2f} x")
    return out


def print_report(res: dict[str, Any], targets: dict[str, float], saved_s: float | None,
                 command: str) -> None:
    table = rows(res, targets, saved_s)
    print(f"\nsunsim renderer benchmark: {res['preset']}, alpha = {res['alpha_deg']:g} deg, "
          f"{res['cpu_count']} CPUs, LLVM backend; {res['total_wall_s']:.0f} s wall"
          f"{' (quick)' if res['quick'] else ''}; load average {res['load_start'][0]:.2f} at "
          f"start, {res['load_end'][0]:.2f} at end")
    print(f"reproduce: {command}\n")
    head = ("figure", "value", "target", "status")
    widths = [max(len(x[i]) for x in (head, *table)) for i in range(4)]
    for line in (head, tuple("-" * w for w in widths), *table):
        print("| " + " | ".join(c.ljust(w) for c, w in zip(line, widths, strict=True)) + " |")
