"""The paper's significance marks (the dagger marks of its tables), tested at the level of configurations.

The paper marks a summary cell with a dagger when "statistically
significant difference over the other summary case in each column":
parallel (``Par.``) against non-parallel (``NP``) configurations.  The claim
is about shapes, so the unit of comparison is the configuration, not the
run: the simulator is deterministic given its seed, and pooling its repeats
into one test would let the p-value follow the number of repeats (and the
spreads we chose for the tank variation), not evidence.

Per column:

- each configuration is summarised by the median of its runs (those that
  reached 0.9 of the step);
- the effect is the ratio of the NP to the Par. geometric means of those
  medians, ``exp(mean ln NP - mean ln Par.)``, with a Welch t interval on the
  log scale (configurations as the observations: 4 and 5 in the paper's
  tables);
- the p-value is the exact two-sided permutation test of the same
  statistic over the configurations' labels (126 relabellings for 4 + 5);
- the paper's effect is the same ratio of its Par. and NP rows' IQR
  midpoints.

A marked cell is *reproduced in direction and size* when the interval
excludes 1 on the paper's side and contains the paper's ratio; *in direction
only* when it excludes 1 on the paper's side but not the paper's ratio;
*opposite* when it excludes 1 on the other side; *inconclusive* when it
contains 1 (never counted as agreement); *not tested* with fewer than 2
configurations on a side.  An unmarked cell makes no claim: its effect is
reported next to the paper's, nothing is counted.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..errors import show_value

__all__ = ["PAPER_MARKS", "SIGNIFICANCE_LEVEL", "OUTCOMES", "significance", "format_significance"]

SIGNIFICANCE_LEVEL = 0.05
_PI2, _PI = math.pi / 2, math.pi
#: (table, column label, protocol, steps, metric, paper marked?, paper's direction of NP against Par., column index)
PAPER_MARKS = (
    ("yaw_rise", "pi/2 step", "yaw-step", (_PI2,), "rise_s", True, "faster", 0),
    ("yaw_rise", "pi step", "yaw-step", (_PI,), "rise_s", False, None, 1),
    ("yaw_rise", "overall", "yaw-step", None, "rise_s", True, "faster", 2),
    ("vel_rise", "4 cm/s step", "velocity-step", (0.04,), "rise_s", False, None, 0),
    ("vel_rise", "6 cm/s step", "velocity-step", (0.06,), "rise_s", True, "slower", 1),
    ("vel_rise", "overall", "velocity-step", None, "rise_s", True, "slower", 2),
    ("rms", "v RMS vel only", "velocity-step", None, "v_rms_cm_s", False, None, 0),
    ("rms", "v RMS vel & yaw", "velocity-and-yaw", None, "v_rms_cm_s", False, None, 1),
    ("rms", "yaw RMS yaw only", "yaw-step", None, "yaw_rms_rad", False, None, 2),
    ("rms", "yaw RMS vel & yaw", "velocity-and-yaw", None, "yaw_rms_rad", False, None, 3),
)
OUTCOMES = ("direction and size", "direction only", "opposite", "inconclusive", "not tested")
_PARALLEL = ("parallel-2", "parallel-3", "parallel-4", "parallel-5")
_NON_PARALLEL = ("square", "T", "P", "U", "L")


def _config_medians(runs, configs, protocol, steps, key):
    """``{config: median of its runs' metric}`` for the configurations that have finite, positive values."""
    vals: dict[str, list[float]] = {}
    for r in runs:
        rd = r if isinstance(r, dict) else r.to_dict()
        if rd["config"] in configs and rd["protocol"] == protocol and (steps is None or rd["step"] in steps):
            v = rd["metrics"][key]
            if v is not None and math.isfinite(v) and v > 0:
                vals.setdefault(rd["config"], []).append(float(v))
    return {c: float(np.median(v)) for c, v in vals.items()}


def _paper_ratio(paper_tables, table, col):
    rows = paper_tables[table]["rows"]
    par, np_ = (0.5 * sum(rows["Par."][col]), 0.5 * sum(rows["NP"][col]))
    return np_ / par


def _permutation_p(a, b):
    both = np.concatenate([a, b])
    obs = abs(b.mean() - a.mean())
    n, k = both.size, b.size
    hits = total = 0
    for idx in itertools.combinations(range(n), k):
        mask = np.zeros(n, bool)
        mask[list(idx)] = True
        total += 1
        hits += abs(both[mask].mean() - both[~mask].mean()) >= obs - 1e-12
    return hits / total


def significance(runs, paper_tables, *, level: float = SIGNIFICANCE_LEVEL) -> list[dict]:
    """Par. against NP for every marked (and unmarked) column of the paper's tables, configurations as units.

    Parameters
    ----------
    runs : sequence of ExperimentRun or their dicts
    paper_tables : dict
        The paper's tables (:data:`.experiments.PAPER_TABLES`), for its effects.
    level : float
        ``1 - level`` is the confidence of the effect's interval and
        ``level`` the permutation test's threshold (default 0.05).

    Returns
    -------
    list of dict
        Per column: ``table``, ``column``, ``metric``, ``paper_marked``,
        ``paper_direction``, ``paper_ratio`` (NP / Par. of the paper's IQR
        midpoints), ``n_par``, ``n_np`` (configurations), ``medians`` (per
        configuration), ``ratio`` and ``ratio_interval`` (NP / Par., the
        simulator's), ``p`` (permutation test), ``sim_direction``,
        ``outcome`` (one of :data:`OUTCOMES` for a marked column; None for an
        unmarked one), ``size_consistent`` (the paper's ratio inside the
        interval).
    """
    from scipy import stats

    if not 0.0 < level < 1.0:
        raise ValueError(f"level={show_value(level)} must be in (0, 1)")
    out = []
    for table, column, proto, steps, key, marked, direction, col in PAPER_MARKS:
        a = _config_medians(runs, _PARALLEL, proto, steps, key)
        b = _config_medians(runs, _NON_PARALLEL, proto, steps, key)
        row = {"table": table, "column": column, "metric": key, "paper_marked": marked,
               "paper_direction": direction, "paper_ratio": _paper_ratio(paper_tables, table, col), "n_par": len(a),
               "n_np": len(b), "medians": {**a, **b}, "ratio": math.nan, "ratio_interval": (math.nan, math.nan),
               "p": math.nan, "sim_direction": None, "outcome": "not tested" if marked else None,
               "size_consistent": None}
        if len(a) >= 2 and len(b) >= 2:
            la, lb = np.log(list(a.values())), np.log(list(b.values()))
            diff = float(lb.mean() - la.mean())
            va, vb = la.var(ddof=1) / la.size, lb.var(ddof=1) / lb.size
            se = math.sqrt(va + vb)
            if se > 0:
                nu = (va + vb) ** 2 / (va ** 2 / (la.size - 1) + vb ** 2 / (lb.size - 1))
                q = float(stats.t.ppf(1.0 - level / 2.0, nu))
                lo, hi = math.exp(diff - q * se), math.exp(diff + q * se)
            else:
                lo = hi = math.exp(diff)
            ratio = math.exp(diff)
            up = "slower" if key == "rise_s" else "higher"
            down = "faster" if key == "rise_s" else "lower"
            sim_dir = up if ratio > 1 else down
            paper_side = None if direction is None else (1.0 if direction in ("slower", "higher") else -1.0)
            consistent = lo <= row["paper_ratio"] <= hi
            outcome = None
            if marked:
                if lo <= 1.0 <= hi:
                    outcome = "inconclusive"
                elif (ratio > 1) == (paper_side > 0):
                    outcome = "direction and size" if consistent else "direction only"
                else:
                    outcome = "opposite"
            row.update(ratio=ratio, ratio_interval=(lo, hi), p=_permutation_p(la, lb), sim_direction=sim_dir,
                       outcome=outcome, size_consistent=consistent)
        out.append(row)
    return out


def format_significance(rows, *, level: float = SIGNIFICANCE_LEVEL) -> list[str]:
    """Text lines: each column's effect (NP / Par., configurations as units) next to the paper's, and the verdict."""
    pc = f"{100 * (1 - level):.0f} %"
    lines = [f"Par. against NP, configurations as units (each one's median run; effect = NP / Par. of the geometric "
             f"means, Welch {pc} interval; exact permutation p over the configurations' labels)",
             f"  {'table':9s} {'column':18s} {'paper':13s} {'paper NP/Par.':>13s}  {'sim NP/Par. [' + pc + ']':28s} "
             f"{'p':>6s}  {'configs':8s} verdict"]
    for r in rows:
        paper = f"+ NP {r['paper_direction']}" if r["paper_marked"] else "no mark"
        head = f"  {r['table']:9s} {r['column']:18s} {paper:13s} {r['paper_ratio']:13.2f}  "
        n = f"{r['n_par']} | {r['n_np']}"
        if not math.isfinite(r["ratio"]):
            lines.append(head + f"{'—':28s} {'':>6s}  {n:8s} "
                         + ("not tested (fewer than 2 configurations a side)" if r["paper_marked"] else "no claim"))
            continue
        lo, hi = r["ratio_interval"]
        eff = f"{r['ratio']:.2f} [{lo:.2f}, {hi:.2f}]"
        if r["paper_marked"]:
            verdict = {"direction and size": "reproduced in direction and size",
                       "direction only": "reproduced in direction, not in size",
                       "opposite": "opposite direction",
                       "inconclusive": "inconclusive (interval contains 1; not agreement)"}[r["outcome"]]
        else:
            verdict = "no claim; paper's size " + ("inside" if r["size_consistent"] else "outside") + " the interval"
        lines.append(head + f"{eff:28s} {r['p']:6.3f}  {n:8s} {verdict}")
    marked = [r for r in rows if r["paper_marked"]]
    counts = {o: [r for r in marked if r["outcome"] == o] for o in OUTCOMES}
    if len(counts["not tested"]) == len(marked):
        lines.append(f"  none of the paper's {len(marked)} marks could be tested: too few configurations on a side "
                     f"(the test needs at least 2 parallel and 2 non-parallel)")
    else:
        parts = [f"{len(v)} {k}" for k, v in counts.items() if v]
        lines.append(f"  of the paper's {len(marked)} marks: " + ", ".join(parts)
                     + "; reproduced in direction and size: "
                     + (", ".join(r["table"] + " " + r["column"] for r in counts["direction and size"]) or "none"))
    return lines
