"""The experiments the paper reports without a table: the L without a wake model, and the six-boat raft.

``no-wake``
    The paper's footnote (Sec. IV): without hydrodynamic modelling the yaw
    tracking error while swimming of the L configuration grows by 89 %, mean
    0.21 rad, IQR [0.15, 0.26] rad, against mean 0.11 rad, IQR [0.051, 0.17]
    rad with the wake model.  We run the velocity-and-yaw protocol on L with
    the controller's ``wake_rule="amplitude"`` (the paper's) and ``"none"``,
    paired (the same seeds and tank variation for both), in the same plant,
    whose wake follows the paper's table.
``six``
    The six-boat raft of the paper's Figs. 1 and 6 (``six``: three columns of
    two), through the whole protocol.  The paper shows it only in figures, so
    there is nothing to compare with; the run shows the controller and guard
    on a raft larger than the tables'.
"""

from __future__ import annotations

import math

import numpy as np

from .metrics import iqr

__all__ = ["PAPER_NO_WAKE", "run_supplement", "no_wake_experiment", "six_boat_experiment", "format_supplement"]

#: The paper's footnote: yaw RMS while swimming, L configuration (rad).
PAPER_NO_WAKE = {"with wake": {"mean": 0.11, "iqr": (0.051, 0.17)},
                 "no wake": {"mean": 0.21, "iqr": (0.15, 0.26)}, "increase": 0.89}


def _runs(cfg, proto, steps, repeats, seed, tag, *, design, plant, mocap, variation, **kw):
    from .experiments import _seed, run_protocol

    out = []
    for si, step in enumerate(steps):
        for rep in range(repeats):
            s = _seed(seed, tag, si, rep)
            pl, off = variation.draw(plant, s) if variation is not None else (plant, None)
            out.append(run_protocol(cfg, proto, step, design=design, seed=s, plant=pl, mocap=mocap, repeat=rep,
                                    initial_offset=off, **kw))
    return out


def _summary(vals) -> dict:
    v = np.array([x for x in vals if x is not None and math.isfinite(x)])
    return {"mean": float(v.mean()) if v.size else math.nan, "iqr": iqr(v), "n": int(v.size), "runs": len(vals)}


def no_wake_experiment(*, repeats=5, seed=0, design=None, plant=None, mocap=None, variation=None) -> dict:
    """Yaw RMS while swimming on L with and without the controller's wake model (paired runs)."""
    from .experiments import DEFAULT_STEPS

    res = {}
    for label, rule in (("with wake", "amplitude"), ("no wake", "none")):
        runs = _runs("L", "velocity-and-yaw", DEFAULT_STEPS["velocity-and-yaw"], repeats, seed, 501, design=design,
                     plant=plant, mocap=mocap, variation=variation, wake_rule=rule)
        res[label] = _summary([r.metrics["yaw_rms_rad"] for r in runs])
        res[label]["v_rms_cm_s"] = _summary([r.metrics["v_rms_cm_s"] for r in runs])
    a, b = res["with wake"]["mean"], res["no wake"]["mean"]
    res["increase"] = (b - a) / a if a > 0 else math.nan
    res["paper"] = PAPER_NO_WAKE
    return res


def six_boat_experiment(*, repeats=5, seed=0, design=None, plant=None, mocap=None, variation=None) -> dict:
    """The whole protocol on the six-boat raft: rise, RMS, guard interventions, contacts, least clearance."""
    from .experiments import DEFAULT_STEPS, PROTOCOLS

    out = {}
    for pi_, proto in enumerate(PROTOCOLS):
        runs = _runs("six", proto, DEFAULT_STEPS[proto], repeats, seed, 601 + pi_, design=design, plant=plant,
                     mocap=mocap, variation=variation)
        key = "yaw_rms_rad" if proto == "yaw-step" else "v_rms_cm_s"
        m = [r.metrics for r in runs]
        out[proto] = {
            "rise_s": _summary([x["rise_s"] for x in m]),
            "rms": _summary([x[key] for x in m]),
            "rms_unit": "rad" if proto == "yaw-step" else "cm/s",
            "yaw_rms_rad": _summary([x["yaw_rms_rad"] for x in m]) if proto == "velocity-and-yaw" else None,
            "interventions": int(sum(x["interventions"] for x in m)),
            "contacts": int(sum(x["contacts"] for x in m)),
            "least_clearance_m": min((x["least_clearance_m"] for x in m if x["least_clearance_m"] is not None),
                                     default=None),
        }
    return out


def run_supplement(*, repeats=5, seed=0, design=None, plant=None, mocap=None, variation=None, progress=None) -> dict:
    """Both supplementary experiments (see the module docstring)."""
    kw = dict(repeats=repeats, seed=seed, design=design, plant=plant, mocap=mocap, variation=variation)
    nw = no_wake_experiment(**kw)
    if progress is not None:
        progress("L without the wake model: done")
    six = six_boat_experiment(**kw)
    if progress is not None:
        progress("six-boat raft: done")
    return {"no_wake": nw, "six": six}


def _pair(p, d=3):
    a, b = p
    return "—" if not (math.isfinite(a) and math.isfinite(b)) else f"[{a:.{d}f}, {b:.{d}f}]"


def format_supplement(sup: dict) -> list[str]:
    lines = []
    nw = sup.get("no_wake")
    if nw:
        p = nw["paper"]
        lines.append("L without the wake model (velocity-and-yaw, yaw RMS while swimming; paper's footnote)")
        for label in ("with wake", "no wake"):
            s = nw[label]
            lines.append(f"  {label:10s} sim mean {s['mean']:.3f} rad, IQR {_pair(s['iqr'])} rad ({s['n']} runs) | "
                         f"paper mean {p[label]['mean']:.2f} rad, IQR {_pair(p[label]['iqr'])} rad")
        inc = nw["increase"]
        lines.append(f"  increase of the mean: sim {100 * inc:+.0f} % | paper +{100 * p['increase']:.0f} %")
    six = sup.get("six")
    if six:
        lines.append("Six-boat raft ('six', three columns of two; the paper shows it only in figures)")
        for proto, c in six.items():
            lc = c["least_clearance_m"]
            extra = (f", yaw RMS {_pair(c['yaw_rms_rad']['iqr'])} rad" if c.get("yaw_rms_rad") else "")
            lines.append(f"  {proto:17s} rise {_pair(c['rise_s']['iqr'], 1)} s ({c['rise_s']['n']} of "
                         f"{c['rise_s']['runs']} reach 0.9), RMS {_pair(c['rms']['iqr'])} {c['rms_unit']}{extra}; "
                         f"guard interventions {c['interventions']}, contacts {c['contacts']}, least clearance "
                         f"{'n/a' if lc is None else f'{1000 * lc:.1f} mm'}")
    return lines
