"""The paper's significance tests (the dagger marks of its tables), run on the simulator's repeats.

The paper marks a summary cell with a dagger when "statistically
significant difference over the other summary case in each column": parallel
(``Par.``) against non-parallel (``NP``) runs.  It does not name the test; we
use the two-sided Mann-Whitney U test (``scipy.stats.mannwhitneyu``; the
tables report medians and quartiles, not means) at ``alpha = 0.05`` on the
runs that reached 0.9 of the step.  A mark is *reproduced* when the
simulator's test is significant in the paper's direction; an unmarked cell
agrees when the simulator's is not significant.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["PAPER_MARKS", "SIGNIFICANCE_LEVEL", "significance", "format_significance"]

SIGNIFICANCE_LEVEL = 0.05
_PI2, _PI = math.pi / 2, math.pi
#: (table, column label, protocol, steps, metric, paper marked?, paper's direction of NP against Par.)
PAPER_MARKS = (
    ("yaw_rise", "pi/2 step", "yaw-step", (_PI2,), "rise_s", True, "faster"),
    ("yaw_rise", "pi step", "yaw-step", (_PI,), "rise_s", False, None),
    ("yaw_rise", "overall", "yaw-step", None, "rise_s", True, "faster"),
    ("vel_rise", "4 cm/s step", "velocity-step", (0.04,), "rise_s", False, None),
    ("vel_rise", "6 cm/s step", "velocity-step", (0.06,), "rise_s", True, "slower"),
    ("vel_rise", "overall", "velocity-step", None, "rise_s", True, "slower"),
    ("rms", "v RMS vel only", "velocity-step", None, "v_rms_cm_s", False, None),
    ("rms", "v RMS vel & yaw", "velocity-and-yaw", None, "v_rms_cm_s", False, None),
    ("rms", "yaw RMS yaw only", "yaw-step", None, "yaw_rms_rad", False, None),
    ("rms", "yaw RMS vel & yaw", "velocity-and-yaw", None, "yaw_rms_rad", False, None),
)
_PARALLEL = ("parallel-2", "parallel-3", "parallel-4", "parallel-5")
_NON_PARALLEL = ("square", "T", "P", "U", "L")


def _values(runs, configs, protocol, steps, key):
    out = []
    for r in runs:
        rd = r if isinstance(r, dict) else r.to_dict()
        if rd["config"] in configs and rd["protocol"] == protocol and (steps is None or rd["step"] in steps):
            v = rd["metrics"][key]
            if v is not None and math.isfinite(v):
                out.append(float(v))
    return np.array(out)


def significance(runs, *, level: float = SIGNIFICANCE_LEVEL) -> list[dict]:
    """Par. against NP for every marked (and unmarked) column of the paper's tables.

    Parameters
    ----------
    runs : sequence of ExperimentRun or their dicts
    level : float
        Significance level (default 0.05).

    Returns
    -------
    list of dict
        Per column: ``table``, ``column``, ``paper_marked``, ``paper_direction``,
        ``n_par``, ``n_np``, ``median_par``, ``median_np``, ``p``,
        ``sim_marked``, ``sim_direction``, ``agrees``.
    """
    from scipy import stats

    if not 0.0 < level < 1.0:
        raise ValueError(f"level={level!r} must be in (0, 1)")
    out = []
    for table, column, proto, steps, key, marked, direction in PAPER_MARKS:
        a = _values(runs, _PARALLEL, proto, steps, key)
        b = _values(runs, _NON_PARALLEL, proto, steps, key)
        row = {"table": table, "column": column, "metric": key, "paper_marked": marked, "paper_direction": direction,
               "n_par": int(a.size), "n_np": int(b.size), "median_par": math.nan, "median_np": math.nan,
               "p": math.nan, "sim_marked": None, "sim_direction": None, "agrees": None}
        if a.size >= 3 and b.size >= 3:
            p = float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)
            mp, mn = float(np.median(a)), float(np.median(b))
            sim_dir = "faster" if mn < mp else "slower"
            if key != "rise_s":
                sim_dir = "lower" if mn < mp else "higher"
            sig = p < level
            agrees = (sig and sim_dir == direction) if marked else (not sig)
            row.update(median_par=mp, median_np=mn, p=p, sim_marked=sig, sim_direction=sim_dir, agrees=agrees)
        out.append(row)
    return out


def format_significance(rows) -> list[str]:
    """Text lines: each column's paper mark next to the simulator's test."""
    lines = ["Significance, NP against Par. (two-sided Mann-Whitney U, p < 0.05; the paper's dagger marks)",
             f"  {'table':9s} {'column':18s} {'paper':12s} {'sim median Par. | NP':24s} {'p':>9s}  {'sim':14s} agrees"]
    for r in rows:
        unit = {"rise_s": "s", "v_rms_cm_s": "cm/s", "yaw_rms_rad": "rad"}[r["metric"]]
        paper = f"+ NP {r['paper_direction']}" if r["paper_marked"] else "no mark"
        if r["sim_marked"] is None:
            lines.append(f"  {r['table']:9s} {r['column']:18s} {paper:12s} too few runs ({r['n_par']} | {r['n_np']})")
            continue
        med = f"{r['median_par']:.3g} | {r['median_np']:.3g} {unit}"
        sim = f"+ NP {r['sim_direction']}" if r["sim_marked"] else f"n.s. ({r['sim_direction']})"
        lines.append(f"  {r['table']:9s} {r['column']:18s} {paper:12s} {med:24s} {r['p']:9.2g}  {sim:14s} "
                     f"{'yes' if r['agrees'] else 'no'}")
    marked = [r for r in rows if r["paper_marked"]]
    rep = [r for r in marked if r["agrees"]]
    lines.append(f"  the simulator reproduces {len(rep)} of the paper's {len(marked)} marks"
                 + (f" ({', '.join(r['table'] + ' ' + r['column'] for r in rep)})" if rep else ""))
    return lines
