"""Timing tolerances of the paper's design: the rigorous bisection against a dense sampled search.

Prints (one command, ``python benchmarks/bench_tolerances.py [--quick]``):

- the time of :func:`~modboat_verify.proof.tolerances.timing_tolerances` and
  the tolerances it proves;
- a sampled search over actual motor paths, simulated in time from the model
  (each motor at the slew rate from its own start time; each waveform on its
  own clock), measured with the kernel: for each skew on a grid, the least
  clearance over random jumps between reachable boundary points (X) or random
  pairs of offset waveforms (H, V), per pair kind; the least skew where the
  sampled search finds contact is an *upper* bound of the true tolerance, the
  proven one a lower bound;
- with ``--figure DIR``: least clearance against start skew and against
  clock offset, per pair kind, with the certified tolerance marked.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from modboat_verify import TailDesign
from modboat_verify.kernel.clearance import signed_clearance
from modboat_verify.proof.regions import _ratio_cases, boundary_sets
from modboat_verify.proof.tolerances import timing_tolerances

PI = math.pi


def _sample_sets(sets, rng, n):
    idx = rng.integers(len(sets), size=n)
    out = np.empty((n, 2))
    for k, i in enumerate(idx):
        poly = np.asarray(sets[i][1])
        out[k] = rng.dirichlet(np.ones(len(poly))) @ poly
    return out


def _sample_sets_edges(sets, rng, n):
    """Boundary points biased to the sets' edges and corners (where the worst jumps start and end)."""
    pts = _sample_sets(sets, rng, n)
    for k in range(n):
        poly = np.asarray(sets[rng.integers(len(sets))][1])
        if rng.random() < 0.5:
            i = rng.integers(len(poly))
            t = rng.random()
            pts[k] = (1 - t) * poly[i] + t * poly[(i + 1) % len(poly)]
    return pts


def least_jump_clearance(design, kind, ratio, sigma, delta, rng, n=4000, k=48):
    """Least kernel clearance over ``n`` random skewed jumps of one pair kind (m), and where."""
    sets = boundary_sets(design, kind=kind, ratio=ratio)
    p = _sample_sets_edges(sets, rng, n)
    q = _sample_sets_edges(sets, rng, n)
    s = design.slew_rate
    tb = rng.choice([-1.0, 1.0], size=n) * sigma * rng.random(n) ** 0.1  # mostly near the bound
    d = q - p
    t0 = np.minimum(0.0, tb)
    t1 = np.maximum(0.0, tb) + np.max(np.abs(d), axis=1) / s
    ts = t0[:, None] + (t1 - t0)[:, None] * np.linspace(0.0, 1.0, k)[None, :]
    u = np.clip(s * ts, 0.0, np.abs(d[:, :1]))
    v = np.clip(s * (ts - tb[:, None]), 0.0, np.abs(d[:, 1:]))
    a = p[:, :1] + np.sign(d[:, :1]) * u
    b = p[:, 1:] + np.sign(d[:, 1:]) * v
    c = signed_clearance(design, kind, a.ravel(), b.ravel())
    j = int(np.argmin(c))
    return float(c[j]), (float(a.ravel()[j]), float(b.ravel()[j]))


def least_cycle_clearance(design, kind, ratio, delta, rng, n=20000):
    """Least kernel clearance over random pairs of waveforms whose clocks differ by up to ``delta`` (m)."""
    amax = design.amplitude_max
    w = 2.0 * PI / design.period_min_s
    th = rng.uniform(0, 2 * PI, n)
    off = rng.choice([-1.0, 1.0], n) * delta * rng.random(n) ** 0.1
    if kind == "horizontal":
        p0a = rng.choice([0.0, PI], n)
        p0b = rng.choice([0.0, PI], n)
        aa = amax * rng.random(n) ** 0.3
        ab = amax * rng.random(n) ** 0.3
    else:
        p0a = p0b = rng.choice([0.0, PI], n)
        aa = amax * rng.random(n) ** 0.3
        ab = np.minimum(amax, aa * rng.uniform(1.0, ratio, n))
    a = p0a + aa * np.cos(th) * np.cos(p0a)
    b = p0b + ab * np.cos(th - w * off) * np.cos(p0b)
    c = signed_clearance(design, kind, a, b)
    j = int(np.argmin(c))
    return float(c[j]), (float(a[j]), float(b[j]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer samples and a coarser grid")
    ap.add_argument("--figure", metavar="DIR", help="write tolerance-start-skew.png and tolerance-clock-offset.png")
    args = ap.parse_args(argv)
    d = TailDesign.modboat()
    t = time.perf_counter()
    tol = timing_tolerances(d, precision_s=1e-3)
    print(f"timing_tolerances: {time.perf_counter() - t:.1f} s")
    for line in tol["hints"]:
        print("  " + line)
    rng = np.random.default_rng(0)
    n = 1500 if args.quick else 6000
    ratios = [c["ratio"] for c in _ratio_cases(d)]
    s_proven = tol["start_skew_s"]["safe_up_to"]
    c_proven = tol["clock_offset_s"]["safe_up_to"]

    sig_grid = np.arange(0.0, 0.30001, 0.02 if args.quick else 0.01)
    x_rows = {}
    for kind, ratio in [("horizontal", 1.0)] + [("vertical", r) for r in ratios[:1]]:
        vals = []
        for sg in sig_grid:
            vals.append(least_jump_clearance(d, kind, ratio, float(sg), tol["start_skew_s"]["clock_offset_s"],
                                             rng, n=n)[0])
        x_rows[f"{kind}" + ("" if kind == "horizontal" else f" ratio {ratio:.3g}")] = vals
    print("\nsampled least clearance of cycle changes against start skew (mm), clock offset "
          f"{tol['start_skew_s']['clock_offset_s'] * 1e3:g} ms:")
    print("  skew ms  " + "  ".join(f"{k:>20}" for k in x_rows))
    first = None
    for i, sg in enumerate(sig_grid):
        row = [x_rows[k][i] for k in x_rows]
        if first is None and min(row) <= 0.0:
            first = sg
        print(f"  {sg * 1e3:7.0f}  " + "  ".join(f"{v * 1e3:20.3f}" for v in row))
    print(f"start skew: proven {s_proven * 1e3:.1f} ms; sampled first contact "
          + ("none on the grid" if first is None else f"at {first * 1e3:.0f} ms")
          + (f" (the proof reaches {s_proven / first * 100:.0f} % of it)" if first else ""))

    del_grid = np.arange(0.0, 0.1501, 0.01 if args.quick else 0.005)
    c_rows = {}
    for kind, ratio in [("horizontal", 1.0), ("vertical", max(ratios))]:
        c_rows[kind] = [least_cycle_clearance(d, kind, ratio, float(dl), rng, n=4 * n)[0] for dl in del_grid]
    print("\nsampled least clearance within a cycle against clock offset (mm), at the shortest period "
          f"{d.period_min_s:g} s:")
    print("  offset ms  " + "  ".join(f"{k:>12}" for k in c_rows))
    firstc = None
    for i, dl in enumerate(del_grid):
        row = [c_rows[k][i] for k in c_rows]
        if firstc is None and min(row) <= 0.0:
            firstc = dl
        print(f"  {dl * 1e3:9.0f}  " + "  ".join(f"{v * 1e3:12.3f}" for v in row))
    print(f"clock offset: proven {c_proven * 1e3:.1f} ms; sampled first contact "
          + ("none on the grid" if firstc is None else f"at {firstc * 1e3:.0f} ms")
          + (f" (the proof reaches {c_proven / firstc * 100:.0f} % of it)" if firstc else ""))

    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from pathlib import Path

        out = Path(args.figure)
        out.mkdir(parents=True, exist_ok=True)
        for name, grid, rows, proven, xl in (
            ("tolerance-start-skew.png", sig_grid, x_rows, s_proven, "start skew at a cycle change [ms]"),
            ("tolerance-clock-offset.png", del_grid, c_rows, c_proven, "clock offset within a cycle [ms]"),
        ):
            fig, ax = plt.subplots(figsize=(6.4, 4.0))
            for k, vals in rows.items():
                ax.plot(grid * 1e3, np.array(vals) * 1e3, marker=".", label=k)
            ax.axhline(0.0, color="k", lw=0.8)
            ax.axvline(proven * 1e3, color="tab:red", ls="--", label=f"certified {proven * 1e3:.1f} ms")
            ax.set_xlabel(xl)
            ax.set_ylabel("least sampled clearance [mm]")
            ax.set_title(f"{d.name}: {d.motor_summary()}\n" + xl.split(" [")[0] + ", sampled motor paths",
                         fontsize=9)
            ax.legend(fontsize=8)
            fig.tight_layout()
            fig.savefig(out / name, dpi=120)
            plt.close(fig)
            print(f"wrote {out / name}")


if __name__ == "__main__":
    main()
