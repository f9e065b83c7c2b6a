"""Timing tolerances: how much start skew and clock offset the design tolerates, proven by bisection.

For phase-locked motors (:mod:`modboat_verify.kernel.bands`) the checked
regions grow with the skews, so each claim holds on an interval ``[0, t*)``
of each skew.  :func:`timing_tolerances` finds, for the design:

- ``start_skew_s``: the largest start skew at a cycle change for which X
  holds (at the declared clock offset);
- ``clock_offset_s``: the largest clock offset for which H, V, D and X hold
  (X at the declared start skew; D's disc bound holds at any angles, so no
  offset can break it where it holds).

Each is a bisection whose safe end is a proof (every band region ``safe``
under :func:`~modboat_verify.kernel.checker.region_min`) and whose unsafe
end is a value where some band region holds a point of clearance ``<=``
margin: the band covers every motor path, so that point is a witness that
the proof cannot be made there, not necessarily a path that touches.

Speed: a region proven at widths ``w`` with lower bound ``lb`` is proven at
larger widths ``w'`` without a search whenever
``lb - k r_max |w' - w|_1 > margin`` (every point of the larger band lies
within ``w' - w`` per angle of a point of the smaller one; ``k = 1`` for the
jump bands, ``k = 2`` for the cycle bands, which are also cut to a range that
grows), so each bisection step searches only the regions near the binding one.
"""

from __future__ import annotations

import math
import time

from ..kernel.bands import phase_deviation, skew_widths
from ..kernel.checker import diagonal_bound, region_min
from ..kernel.clearance import _check_design, _check_margin
from .band_regions import column_band_regions, horizontal_band_regions, phase_locked_transition_regions
from .regions import _PI, _ratio_cases

__all__ = ["timing_tolerances", "tolerance_hints"]


_STATS = {"searched": 0}


class _Family:
    """One pair kind's band regions as a function of the skews, with proven bounds remembered per region."""

    def __init__(self, design, name, kind, ratio, build, widths, factor, margin):
        self.design, self.name, self.kind, self.ratio = design, name, kind, ratio
        self.build, self.widths, self.factor, self.margin = build, widths, factor, margin
        self.proven: dict = {}  # region label -> (widths, lower bound)

    def check(self, sigma: float, delta: float):
        """``(holds, binding)``: binding is None or (label, witness, least_found) of a failing region."""
        w = self.widths(sigma, delta)
        groups: dict = {}
        for reg in self.build(sigma, delta):
            groups.setdefault(reg["group"], []).append(reg)
        pending = []
        for key, regs in groups.items():
            got = self.proven.get(key)
            bound = -math.inf
            if got is not None:
                (w0, lb0) = got
                bound = lb0 - self.factor * self.design.r_max * sum(max(0.0, a - b) for a, b in zip(w, w0))
                if bound > self.margin:
                    continue  # the group's band lies within the growth of a band proven with this bound
            pending.append((bound, key, regs))
        pending.sort(key=lambda t: t[0])
        for _, key, regs in pending:
            lbs = []
            for reg in regs:
                extra = self.design.r_max * 2.0 * reg.get("slack_rad", 0.0)
                res = region_min(self.design, self.kind, reg["vertices"], margin=self.margin + extra, tol=1e-3,
                                 max_evaluations=200_000)
                if res.status != "safe":
                    return False, {"region": reg["label"],
                                   "witness_rad": [float(res.witness[0]), float(res.witness[1])],
                                   "least_found_m": float(res.least_found), "status": res.status}
                lbs.append(res.lower_bound - extra)
                _STATS["searched"] += 1
            self.proven[key] = (w, min(lbs))
        return True, None


def _families(design, margin):
    """Band families of X (horizontal and each column ratio) and of H and V."""
    amax = design.amplitude_max
    fams = []
    cases = [("horizontal", 1.0, None)] + [("vertical", c["ratio"], c) for c in _ratio_cases(design)]
    for kind, ratio, case in cases:
        def build_x(sigma, delta, kind=kind, ratio=ratio):
            return phase_locked_transition_regions(design, kind=kind, ratio=ratio, start_skew_s=sigma,
                                                   clock_offset_s=delta)
        name = f"X {kind}" + ("" if case is None else f" ratio {ratio:.4g}")
        fams.append(("X", _Family(design, name, kind, ratio, build_x,
                                  lambda s, d: skew_widths(design, s, d), 1.0, margin)))

    def build_h(sigma, delta):
        return horizontal_band_regions(design, clock_offset_s=delta)
    fams.append(("H", _Family(design, "H horizontal", "horizontal", 1.0, build_h,
                              lambda s, d: (0.0, amax * min(1.0, phase_deviation(design, d))), 2.0, margin)))
    for c in _ratio_cases(design):
        def build_v(sigma, delta, r=c["ratio"]):
            return (column_band_regions(design, r, clock_offset_s=delta, phi0=0.0)
                    + column_band_regions(design, r, clock_offset_s=delta, phi0=_PI))
        fams.append(("V", _Family(design, f"V vertical ratio {c['ratio']:.4g}", "vertical", c["ratio"], build_v,
                                  lambda s, d: (0.0, amax * min(2.0, phase_deviation(design, d))), 2.0, margin)))
    return fams


def _bisect(holds_at, declared: float, cap: float, precision: float):
    """``(safe_up_to, unsafe_at, binding, steps)`` of a monotone claim on ``[0, cap]``.

    ``safe_up_to`` is the largest value proven (None when 0 fails);
    ``unsafe_at`` the least value tried that could not be proven (None when
    ``cap`` is proven); ``binding`` the failing region at ``unsafe_at``.
    """
    steps = 0
    ok, why = holds_at(0.0)
    steps += 1
    if not ok:
        return None, 0.0, why, steps
    lo, hi, bind = 0.0, None, None
    x = max(declared, precision, cap / 256.0)
    while x < cap:
        ok, why = holds_at(x)
        steps += 1
        if ok:
            lo = x
            x *= 2.0
        else:
            hi, bind = x, why
            break
    if hi is None:
        ok, why = holds_at(cap)
        steps += 1
        if ok:
            return cap, None, None, steps
        hi, bind = cap, why
    while hi - lo > precision:
        mid = 0.5 * (lo + hi)
        ok, why = holds_at(mid)
        steps += 1
        if ok:
            lo = mid
        else:
            hi, bind = mid, why
    return lo, hi, bind, steps


def timing_tolerances(design=None, *, margin: float = 0.0, precision_s: float = 5e-4,
                      start_skew_s: float | None = None, clock_offset_s: float | None = None) -> dict:
    """The largest start skew (X) and clock offset (H, V, D, X) the design tolerates, proven.

    Parameters
    ----------
    design : TailDesign or None
        Needs a slew rate (``[motors] slew_rate_rad_per_s``).
    margin : float, m
    precision_s : float, s
        Width of the final bisection bracket (each tolerance is proven to
        within this of the largest value the band regions can prove).
    start_skew_s, clock_offset_s : float or None, s
        The skews held fixed while the other is searched; default the
        design's declared ones (0 where it declares none).

    Returns
    -------
    dict
        ``{"model", "slew_rate_rad_per_s", "period_min_s", "precision_s",
        "declared": {...}, "start_skew_s": {...}, "clock_offset_s": {...}}``;
        each tolerance has ``safe_up_to``, ``unsafe_at`` (s, None: not
        reached within the search range ``search_up_to``), ``binding`` (the
        claim, pair, region and witness at ``unsafe_at``), ``declared_within``
        and the held-fixed value of the other skew.

    Examples
    --------
    >>> t = timing_tolerances(precision_s=2e-3)            # doctest: +SKIP
    >>> t["start_skew_s"]["safe_up_to"] > 0.01            # doctest: +SKIP
    True
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    if not (isinstance(precision_s, (int, float)) and not isinstance(precision_s, bool)
            and math.isfinite(precision_s) and 1e-6 <= precision_s <= 0.1):
        raise ValueError(f"precision_s={precision_s!r} must be a time in [1e-6, 0.1] s")
    if design.slew_rate is None:
        raise ValueError("timing tolerances need the design's [motors] slew_rate_rad_per_s")
    sig0 = (design.start_skew_s or 0.0) if start_skew_s is None else float(start_skew_s)
    del0 = (design.clock_offset_s or 0.0) if clock_offset_s is None else float(clock_offset_s)
    fams = _families(design, margin)

    def holds(which, sigma, delta):
        for claim, fam in sorted(fams, key=lambda cf: cf[1].name != getattr(holds, "last", None)):
            if claim not in which:
                continue
            ok, why = fam.check(sigma, delta)
            if not ok:
                holds.last = fam.name
                return False, {"claim": claim, "pair": fam.kind, "case": fam.name,
                               "ratio": fam.ratio if fam.kind == "vertical" else None, **why}
        return True, None

    # start skew: X only; beyond (2 A_max + pi) / s every band is the whole box (the independent model)
    sigma_cap = min(1.0, (2.0 * design.amplitude_max + math.pi) / design.slew_rate)
    delta_cap = design.period_min_s / (2.0 * math.pi)  # w_max delta <= 1: the cycle covers' range
    s_safe, s_bad, s_bind, s_steps = _bisect(lambda s: holds(("X",), s, del0), sig0, sigma_cap, precision_s)
    d_safe, d_bad, d_bind, d_steps = _bisect(lambda d: holds(("H", "V", "X"), sig0, d), del0, delta_cap,
                                             precision_s)
    db = diagonal_bound(design, margin=margin)
    for b in (s_bind, d_bind):
        if b is not None:
            b["witness_clearance_m"] = b.pop("least_found_m")
    out = {
        "model": "phase-locked",
        "slew_rate_rad_per_s": design.slew_rate,
        "period_min_s": design.period_min_s,
        "precision_s": float(precision_s),
        "declared": {"start_skew_s": design.start_skew_s, "clock_offset_s": design.clock_offset_s},
        "start_skew_s": {
            "claims": ["X"],
            "clock_offset_s": del0,
            "safe_up_to": s_safe,
            "unsafe_at": s_bad,
            "search_up_to": sigma_cap,
            "binding": s_bind,
            "declared_within": s_safe is not None and design.start_skew_s is not None
            and design.start_skew_s <= s_safe,
            "band_rad_per_s": design.slew_rate,
            "steps": s_steps,
        },
        "clock_offset_s": {
            "claims": ["H", "V", "D", "X"],
            "start_skew_s": sig0,
            "safe_up_to": d_safe,
            "unsafe_at": d_bad,
            "search_up_to": delta_cap,
            "binding": d_bind,
            "declared_within": d_safe is not None and design.clock_offset_s is not None
            and design.clock_offset_s <= d_safe,
            "d_note": ("D: the disc bound 2 sqrt(2) r_t - 2 r_max holds at any angles, so no clock offset breaks it"
                       if db["holds"] else "D: the disc bound does not settle D; D is checked at all angles"),
            "steps": d_steps,
        },
        "statement": ("bisection over the band regions (phase-locked paths widened by the skews); the safe end is a "
                      "proof over the continuum, the unsafe end a point of a band region with clearance <= margin "
                      "(bands over-approximate the paths, so contact there is possible, not shown)"),
    }
    out["hints"] = tolerance_hints(out)
    out["seconds"] = time.perf_counter() - t0
    return out


def tolerance_hints(tol: dict) -> list[str]:
    """One line per tolerance, as certify's hints name them ("X holds for start skew <= ... ms at ... rad/s")."""
    out = []
    s = tol["start_skew_s"]
    rate = tol["slew_rate_rad_per_s"]
    if s["safe_up_to"] is None:
        out.append(f"X fails even without start skew at {rate:.1f} rad/s")
    else:
        out.append(f"X holds for start skew <= {s['safe_up_to'] * 1e3:.1f} ms at {rate:.1f} rad/s"
                   + ("" if s["unsafe_at"] is None else f" (not provable at {s['unsafe_at'] * 1e3:.1f} ms: "
                      f"{s['binding']['case']}, {s['binding']['region']})"))
    c = tol["clock_offset_s"]
    if c["safe_up_to"] is None:
        out.append("H, V, D, X fail even without clock offset")
    else:
        out.append(f"H, V, D and X hold for clock offset <= {c['safe_up_to'] * 1e3:.1f} ms at periods >= "
                   f"{tol['period_min_s']:g} s (start skew {c['start_skew_s'] * 1e3:g} ms)"
                   + ("" if c["unsafe_at"] is None else f" (not provable at {c['unsafe_at'] * 1e3:.1f} ms: "
                      f"{c['binding']['case']}, {c['binding']['region']})"))
    return out

