"""The kernel benchmark: how fast the clearance kernel is, against a vectorised shapely baseline.

One run measures, on the same uniformly random motor angles of one pair
kind: batched :func:`~modboat_verify.kernel.clearance.signed_clearance` per pair,
:func:`~modboat_verify.kernel.clearance.collides` per pair, the shapely baseline per
pair (both outlines as 720-vertex polygons, built and queried with the
vectorised ``shapely.polygons``, ``shapely.distance`` and
``shapely.intersects``), the ratios, a warm 1024 x 1024
:func:`~modboat_verify.kernel.clearance.collision_map`, and whether a fresh Python
process's first call recompiles the numba kernels (it should load them from
numba's on-disk cache instead).

Figures are wall-clock times, the best of a few repeats, on whatever machine
runs it; they are printed, never asserted (speed is not a unit test).
``benchmarks/bench_kernel.py`` and ``modboat-verify bench`` both call
:func:`kernel_benchmark`.
"""

from __future__ import annotations

import json
import math
import numbers
import subprocess
import sys
import time

import numpy as np

from .clearance import (
    _check_design,
    collides,
    collision_map,
    pair_offset,
    signed_clearance,
)
from .warmup import warmup

__all__ = ['kernel_benchmark', 'format_kernel_benchmark', 'BASELINE_VERTICES']

#: vertices per outline polygon in the shapely baseline
BASELINE_VERTICES = 720

# Runs in a fresh interpreter: import, first calls, and numba's cache statistics.
_FRESH_SCRIPT = r"""
import json, time
t0 = time.perf_counter()
import numpy as np
import modboat_verify
from modboat_verify import _kernels
from modboat_verify.kernel.clearance import signed_clearance, collides, collision_map
t1 = time.perf_counter()
signed_clearance(None, "vertical", 0.1, 0.2)
t2 = time.perf_counter()
collides(None, "vertical", np.array([0.1]), np.array([0.2]))
collision_map(None, "vertical", n=8)
t3 = time.perf_counter()
names = ("clearance_many", "collides_many", "clearance_grid")
misses = sum(sum(getattr(_kernels, k).stats.cache_misses.values()) for k in names)
hits = sum(sum(getattr(_kernels, k).stats.cache_hits.values()) for k in names)
print(json.dumps({"import_s": t1 - t0, "first_call_s": t2 - t1, "other_first_calls_s": t3 - t2,
                  "cache_hits": hits, "cache_misses": misses}))
"""


def _best_time(fn, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _baseline_polygons(design, phi: np.ndarray, centre, n: int):
    """720-vertex polygons of one boat at each angle in ``phi``, built in one vectorised call."""
    import shapely

    delta = np.linspace(-math.pi, math.pi, n, endpoint=False)
    r = design.radius(delta)
    ang = delta[None, :] + (phi[:, None] - math.pi / 2.0)
    coords = np.stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang)], axis=-1)
    return shapely.polygons(coords)


def _baseline(design, pair, pa: np.ndarray, pb: np.ndarray, n: int):
    import shapely

    dx, dy = pair_offset(design, pair)
    t = time.perf_counter()
    polys_a = _baseline_polygons(design, pa, (0.0, 0.0), n)
    polys_b = _baseline_polygons(design, pb, (dx, dy), n)
    t_build = time.perf_counter() - t
    t = time.perf_counter()
    dist = shapely.distance(polys_a, polys_b)
    hit = shapely.intersects(polys_a, polys_b)
    t_query = time.perf_counter() - t
    return dist, hit, t_build, t_query


def _fresh_process() -> dict:
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _FRESH_SCRIPT], capture_output=True, text=True, timeout=600, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return {"error": str(exc)}
    if proc.returncode != 0:
        tail = proc.stderr.strip().splitlines()[-1:] or ["(no output)"]
        return {"error": f"fresh process exited {proc.returncode}: {tail[0]}"}
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["recompiled"] = out["cache_misses"] > 0
    return out


def kernel_benchmark(
    pairs: int = 200_000,
    *,
    design=None,
    pair: str = "vertical",
    seed: int = 0,
    baseline_pairs: int = 2_000,
    map_n: int = 1024,
    repeats: int = 3,
    fresh_process: bool = True,
) -> dict:
    """Measure the kernel against the shapely baseline on the same random pairs.

    Parameters
    ----------
    pairs : int
        Random angle pairs for the kernel timings (uniform in (-pi, pi]^2).
    design : TailDesign or None
        None means the paper's design.
    pair : str or (float, float)
        Pair kind or offset (m).
    seed : int
        Seed of the random angles.
    baseline_pairs : int
        How many of the same pairs the (slow) shapely baseline runs on.
    map_n : int
        Grid size of the timed collision map.
    repeats : int
        Timings are the best of this many runs.
    fresh_process : bool
        Also time a fresh interpreter's import and first call and report
        whether it recompiled the kernels.

    Returns
    -------
    dict
        JSON-ready figures; times in seconds or microseconds as the key says.

    Examples
    --------
    >>> r = kernel_benchmark(2_000, baseline_pairs=50, map_n=64, repeats=1, fresh_process=False)
    >>> r["signed_clearance_us_per_pair"] > 0
    True
    """
    design = _check_design(design)
    for name, v, lo in (("pairs", pairs, 1), ("baseline_pairs", baseline_pairs, 1), ("repeats", repeats, 1)):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < lo:
            raise ValueError(f"{name}={v!r} must be an integer >= {lo}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"seed={seed!r} must be an integer")
    pair_offset(design, pair)  # validates the pair before any timing
    warmup()
    rng = np.random.default_rng(int(seed))
    pa = math.pi - 2.0 * math.pi * rng.random(int(pairs))  # (-pi, pi]
    pb = math.pi - 2.0 * math.pi * rng.random(int(pairs))

    sc_out = signed_clearance(design, pair, pa, pb)
    t_sc = _best_time(lambda: signed_clearance(design, pair, pa, pb), repeats)
    t_co = _best_time(lambda: collides(design, pair, pa, pb), repeats)

    nb = min(int(baseline_pairs), int(pairs))
    best_build = best_query = math.inf
    for _ in range(repeats):
        dist, hit, t_build, t_query = _baseline(design, pair, pa[:nb], pb[:nb], BASELINE_VERTICES)
        best_build = min(best_build, t_build)
        best_query = min(best_query, t_query)
    kern = sc_out[:nb]
    apart = ~hit
    # sanity, not a test: the two agree where apart and on contact
    agree_apart_m = float(np.max(np.abs(kern[apart] - dist[apart]))) if apart.any() else None
    sign_disagreements = int(np.sum((kern <= 0) != hit))

    map_n = int(map_n)
    collision_map(design, pair, n=map_n)
    t_map = _best_time(lambda: collision_map(design, pair, n=map_n), repeats)

    us_sc = 1e6 * t_sc / pairs
    us_co = 1e6 * t_co / pairs
    us_base = 1e6 * (best_build + best_query) / nb
    us_base_query = 1e6 * best_query / nb
    out = {
        "design": design.name,
        "pair": pair if isinstance(pair, str) else list(pair),
        "seed": int(seed),
        "pairs": int(pairs),
        "baseline_pairs": nb,
        "baseline_vertices": BASELINE_VERTICES,
        "fraction_in_contact": float(np.mean(sc_out <= 0.0)),
        "signed_clearance_us_per_pair": us_sc,
        "collides_us_per_pair": us_co,
        "baseline_us_per_pair": us_base,
        "baseline_query_only_us_per_pair": us_base_query,
        "speedup_signed_clearance": us_base / us_sc,
        "speedup_signed_clearance_query_only": us_base_query / us_sc,
        "speedup_collides": us_base / us_co,
        "baseline_max_abs_difference_apart_m": agree_apart_m,
        "baseline_contact_disagreements": sign_disagreements,
        "map_n": map_n,
        "map_s": t_map,
    }
    if fresh_process:
        out["fresh_process"] = _fresh_process()
    return out


def format_kernel_benchmark(r: dict) -> str:
    """Human-readable lines for a :func:`kernel_benchmark` result (units in every figure)."""
    lines = [
        f"kernel benchmark: design {r['design']}, pair {r['pair']}, {r['pairs']} random pairs (seed {r['seed']}), "
        f"{100 * r['fraction_in_contact']:.1f} % in contact",
        f"  signed_clearance (batched)   {r['signed_clearance_us_per_pair']:9.3f} us/pair",
        f"  collides (batched)           {r['collides_us_per_pair']:9.3f} us/pair",
        f"  shapely baseline ({r['baseline_vertices']} vertices, vectorised distance + intersects, "
        f"{r['baseline_pairs']} pairs)",
        f"    polygons + queries         {r['baseline_us_per_pair']:9.1f} us/pair",
        f"    queries only               {r['baseline_query_only_us_per_pair']:9.1f} us/pair",
        f"  speed-up signed_clearance    {r['speedup_signed_clearance']:9.0f} x "
        f"({r['speedup_signed_clearance_query_only']:.0f} x against queries only)",
        f"  speed-up collides            {r['speedup_collides']:9.0f} x",
    ]
    d = r["baseline_max_abs_difference_apart_m"]
    lines.append(
        "  kernel vs baseline           "
        + (f"max |difference| {d * 1e3:.5f} mm where apart, " if d is not None else "")
        + f"{r['baseline_contact_disagreements']} contact disagreements"
    )
    lines.append(f"  collision_map {r['map_n']}x{r['map_n']} (warm)  {r['map_s']:9.3f} s")
    fp = r.get("fresh_process")
    if fp is not None:
        if "error" in fp:
            lines.append(f"  fresh process                {fp['error']}")
        else:
            lines.append(
                f"  fresh process                import {fp['import_s']:.2f} s, first call {fp['first_call_s']:.2f} s, "
                f"{'RECOMPILED' if fp['recompiled'] else 'no recompilation'} "
                f"({fp['cache_hits']} cache hits, {fp['cache_misses']} misses)"
            )
    return "\n".join(lines)
