"""The proof obligations of SPEC §5 (H, V, A, B, D, K, X, R), one function per claim.

Each function states one of the paper's safety claims (or a question the paper
leaves open) as a question about sets of motor angles of one neighbour pair,
hands those sets to the one checker (:func:`~modboat_verify.checker.region_min`),
and returns an :class:`ObligationResult`: whether the claim holds, the least
clearance with the bound that makes it a proof, where it occurs, and the
findings (things the paper does not say) with concrete counterexamples.

The sets (all convex polygons in ``(phi_a, phi_b)``, unwrapped, rad):

- **H** (horizontal pair, any ``phi0`` of each boat, any amplitudes in
  ``[0, A_max]``): phase lock puts the pair at
  ``(phi0_a + s_a A_a c, phi0_b + s_b A_b c)`` with ``s = cos(phi0)`` and
  ``c = cos(wt)`` in ``[-1, 1]``.  Over all amplitudes this is the two
  "same-sign" quadrant squares of side ``A_max`` at ``(phi0_a, phi0_b)``
  (:func:`horizontal_regions`).
- **V** (column pair, shared ``phi0``): front amplitude ``a``, rear ``b``
  with ``b / a`` between 1 and the wake ratio ``r``, both clipped to
  ``A_max``.  The union of the cycle segments is a fan: the triangle
  ``(0, 0), (A/r, A), (A, A)`` (for ``r >= 1``) and its mirror, about
  ``(phi0, phi0)`` (:func:`column_regions`).  It contains every motion of
  the paper's amplitude rule and of the ``thrust`` rule (whose ratio varies
  in ``[1, r]``).
- **B**: the paper's construction (a line through the centreline point
  ``(0, 0)`` whose slope grows from 0) and the capped fan; ``gamma_max`` is the
  least slope at which the union of lines (a wedge, convex) or the fan
  first touches, by bisection (:func:`gamma_max`).
- **X**: at a cycle boundary each boat sits at ``phi0 + A cos(phi0)``; the
  jump to the next cycle's start goes along the segment (``synchronized``) or
  anywhere in the spanned rectangle (``independent``); over all reachable
  boundary points that is the convex hull (resp. the bounding box) of two
  boundary sets (:func:`transition_regions`).

Soundness: ``region_min`` returns ``safe`` only when its lower bound (kernel
samples minus the kernel error bound minus ``r_max`` times the distance to a
sample, SPEC §3) exceeds the margin everywhere in the region; a ``safe``
result is a proof for the continuum of angles.  A witness is a point where the
kernel finds clearance ``<= margin``; every witness reported here is also
re-evaluated with the independent shapely reference.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Iterable

import numpy as np

from .allocation import allocate
from .checker import diagonal_bound, region_min
from .clearance import _check_design, _check_margin, kernel_error_bound, signed_clearance
from .controller import amplitudes_for_forces
from .design import TailDesign
from .lattice import Lattice

__all__ = [
    "Finding",
    "ObligationResult",
    "OBLIGATION_IDS",
    "horizontal_regions",
    "column_regions",
    "wedge_region",
    "boundary_sets",
    "transition_regions",
    "gamma_max",
    "wake_ratios",
    "obligation_h",
    "obligation_v",
    "obligation_a",
    "obligation_b",
    "obligation_d",
    "obligation_k",
    "obligation_x",
    "obligation_r",
]

OBLIGATION_IDS = ("H", "V", "A", "B", "D", "K", "X", "R")
PAPER_GAMMA_MAX = 1.9  # App. B: "a collision occurs at gamma_max ~ 1.9"
_PI = math.pi


# ---------------------------------------------------------------------- result types
@dataclasses.dataclass(frozen=True)
class Finding:
    """Something the paper does not state, with the data that shows it.

    Attributes
    ----------
    id : str
        The obligation it belongs to (``"K"``, ``"X"``, ...).
    message : str
        One or two sentences in plain words.
    data : dict
        JSON-ready evidence (SI units, the unit in each key): a counterexample
        with configuration, commands, angles and clearance where there is one.
    """

    id: str
    message: str
    data: dict = dataclasses.field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"id": self.id, "message": self.message, **self.data}


@dataclasses.dataclass(frozen=True)
class ObligationResult:
    """The outcome of one proof obligation.

    Attributes
    ----------
    id : str
        One of :data:`OBLIGATION_IDS`.
    claim : str
        The claim in our words.
    holds : bool
        Whether the claim holds for this design (and margin).
    safety : bool
        True when a failure means the design is unsafe under the declared
        assumptions (H, V, A, B, D, X); False for claims about consistency or
        an alternative assumption (K, R), whose failures are findings only.
    proven : bool
        True when ``holds`` is established for the continuum (region checks);
        False when it rests on samples (A) or on arithmetic over tables (K).
    min_clearance_m : float or None
        Certified lower bound of the least clearance over the obligation's
        regions (the true clearance is at least this everywhere), m.
    least_found_m : float or None
        Least clearance the kernel found at a point of those regions, m.
    witness : dict or None
        Where ``least_found_m`` occurs (pair kind, angles, the motion it
        belongs to, kernel and shapely-reference clearance there).
    method : str
    bound : dict
        What makes the result a proof: Lipschitz constant (m/rad), kernel
        error bound (m), refinement tolerance (m), margin and margin left (m).
    details : dict
        Per-region or per-value results.
    findings : tuple of Finding
    seconds : float
    """

    id: str
    claim: str
    holds: bool
    safety: bool
    proven: bool
    min_clearance_m: float | None
    least_found_m: float | None
    witness: dict | None
    method: str
    bound: dict
    details: dict
    findings: tuple[Finding, ...] = ()
    seconds: float = 0.0

    def to_dict(self, *, timings: bool = True) -> dict:
        out = {
            "id": self.id,
            "claim": self.claim,
            "holds": self.holds,
            "safety": self.safety,
            "proven": self.proven,
            "min_clearance_m": _num(self.min_clearance_m),
            "least_found_m": _num(self.least_found_m),
            "witness": self.witness,
            "method": self.method,
            "bound": self.bound,
            "details": self.details,
            "findings": [f.to_dict() for f in self.findings],
        }
        if timings:
            out["seconds"] = round(self.seconds, 3)
        return out


def _num(v):
    """JSON-safe float: None for None/nan, floats otherwise (inf as a string)."""
    if v is None:
        return None
    v = float(v)
    if math.isnan(v):
        return None
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


# ---------------------------------------------------------------------- small helpers
def _check_tol(tol) -> float:
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not tol > 0 or math.isnan(tol):
        raise ValueError(f"tol={tol!r} must be a positive length in m")
    return float(tol)


def _check_amax(design: TailDesign, a_max) -> float:
    if a_max is None:
        return design.amplitude_max
    if isinstance(a_max, bool) or not isinstance(a_max, (int, float)) or not 0 < a_max <= _PI:
        raise ValueError(f"a_max={a_max!r} must be an amplitude in (0, pi] rad")
    return float(a_max)


def _check_ratio(ratio) -> float:
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float, np.floating)):
        raise ValueError(f"ratio={ratio!r} must be a positive number (rear / front amplitude)")
    r = float(ratio)
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"ratio={r!r} must be a positive finite number (rear / front amplitude)")
    return r


def _bound(design: TailDesign, margin: float, tol: float, lower: float | None) -> dict:
    left = None if lower is None or not math.isfinite(lower) else lower - margin
    return {
        "lipschitz_m_per_rad": design.r_max,
        "kernel_error_m": kernel_error_bound(design),
        "tol_m": tol if math.isfinite(tol) else None,
        "margin_m": margin,
        "margin_left_m": left,
        "statement": (
            "the true clearance is >= min_clearance_m at every angle pair of every region: kernel samples "
            "minus kernel_error_m minus lipschitz_m_per_rad times the L1 angle distance to a sample"
        ),
    }


def _reference(design: TailDesign, kind: str, a: float, b: float) -> float | None:
    """Shapely-reference clearance at a witness (None if shapely is unavailable)."""
    try:
        from .reference import reference_clearance
    except ImportError:  # pragma: no cover - shapely is a dependency
        return None
    return float(reference_clearance(design, kind, a, b))


def _witness(design: TailDesign, kind: str, res, label: str, extra: dict | None = None, *, reference: bool = True) -> dict:
    a, b = res.witness
    w = {
        "pair": kind,
        "region": label,
        "phi_a_rad": float(a),
        "phi_b_rad": float(b),
        "clearance_m": float(signed_clearance(design, kind, a, b)),
    }
    if reference:
        w["clearance_reference_m"] = _reference(design, kind, a, b)
    if extra:
        w.update(extra)
    return w


def _hull(points) -> np.ndarray:
    """Convex hull (counter-clockwise, no repeated points) of a few 2-D points; degenerate hulls allowed."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float).reshape(-1, 2)})
    if len(pts) <= 2:
        return np.array(pts, dtype=float)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = lower[:-1] + upper[:-1]
    if len(hull) < 2:  # all points equal after dedup cannot happen here; keep the segment case
        hull = [pts[0], pts[-1]]
    return np.array(hull, dtype=float)


def _bbox(points) -> np.ndarray:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    x0, y0 = p.min(axis=0)
    x1, y1 = p.max(axis=0)
    return _hull([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


# ---------------------------------------------------------------------- regions
def horizontal_regions(design=None, *, a_max: float | None = None) -> list[dict]:
    """The eight sets of angles a phase-locked pair can visit: 4 centreline choices x 2 half-cycles.

    Parameters
    ----------
    design : TailDesign or None
    a_max : float, rad, optional
        Amplitude cap; default the design's ``amplitude_max``.

    Returns
    -------
    list of dict
        Each with ``label``, ``phi0`` (pair of rad), ``half`` (+1: ``cos(wt) >= 0``,
        -1: ``cos(wt) <= 0``) and ``vertices`` (ndarray (4, 2), rad): the square
        ``{(phi0_a + s_a u, phi0_b + s_b v) : u, v in half * [0, a_max]}``.

    Examples
    --------
    >>> regs = horizontal_regions()
    >>> len(regs), regs[0]["vertices"].shape
    (8, (4, 2))
    """
    design = _check_design(design)
    amax = _check_amax(design, a_max)
    out = []
    for p0a in (0.0, _PI):
        for p0b in (0.0, _PI):
            sa, sb = (1.0 if p0a == 0.0 else -1.0), (1.0 if p0b == 0.0 else -1.0)
            for half in (1, -1):
                u = half * amax
                verts = [(p0a, p0b), (p0a + sa * u, p0b), (p0a + sa * u, p0b + sb * u), (p0a, p0b + sb * u)]
                out.append(
                    {
                        "label": f"phi0=({_pname(p0a)}, {_pname(p0b)}), cos(wt){'>=' if half > 0 else '<='}0",
                        "phi0": (p0a, p0b),
                        "half": half,
                        "vertices": _hull(verts),
                    }
                )
    return out


def _pname(p0: float) -> str:
    return "0" if p0 == 0.0 else "pi"


def _fan(a_max: float, ratio: float, front_larger: bool) -> list[tuple[float, float]]:
    """Triangle of boundary offsets ``(u_front, u_rear) >= 0`` for a column pair, before placing it."""
    if front_larger:
        # front = ratio x rear (the wake ordering reversed, claim R)
        corner = (a_max, a_max / ratio) if ratio >= 1 else (ratio * a_max, a_max)
    else:
        corner = (a_max / ratio, a_max) if ratio >= 1 else (a_max, ratio * a_max)
    return [(0.0, 0.0), corner, (a_max, a_max)]


def column_regions(design=None, ratio: float = 1.0, *, phi0: float = 0.0, a_max: float | None = None,
                   front_larger: bool = False) -> list[dict]:
    """The fan of angles a column pair visits, for amplitude ratios between 1 and ``ratio``.

    Parameters
    ----------
    design : TailDesign or None
    ratio : float
        Largest ratio of the downstream boat's amplitude to the upstream one's
        (``gamma``).  Both amplitudes are clipped to ``a_max``.
    phi0 : {0.0, pi}, rad
        The column's shared centreline.
    a_max : float, rad, optional
    front_larger : bool
        False (the paper): the rear boat has the larger amplitude.  True: the
        front boat does (wake counted along the direction of travel in reverse).

    Returns
    -------
    list of dict
        Two regions (``half`` = +1, -1), each a triangle ``vertices`` (3, 2) in
        (front, rear) angles, containing every cycle segment of the pair.

    Examples
    --------
    >>> [r["vertices"].round(3).tolist() for r in column_regions(None, 1.25)][0]
    [[0.0, 0.0], [2.5, 2.5], [2.0, 2.5]]
    """
    design = _check_design(design)
    amax = _check_amax(design, a_max)
    r = _check_ratio(ratio)
    if phi0 not in (0.0, _PI):
        raise ValueError(f"phi0={phi0!r} must be 0 or pi rad")
    s = 1.0 if phi0 == 0.0 else -1.0
    tri = _fan(amax, r, front_larger)
    out = []
    for half in (1, -1):
        verts = [(phi0 + s * half * u, phi0 + s * half * v) for u, v in tri]
        out.append(
            {
                "label": f"column phi0={_pname(phi0)}, ratio<={r:.4g}, cos(wt){'>=' if half > 0 else '<='}0",
                "phi0": (phi0, phi0),
                "half": half,
                "ratio": r,
                "vertices": _hull(verts),
            }
        )
    return out


def wedge_region(slope: float, *, centre=(0.0, 0.0), half: int = 1, low_slope: float = 0.0) -> np.ndarray:
    """Union of the lines through ``centre`` with slopes in ``[low_slope, slope]``, inside the square of half-side pi.

    This is the paper's construction (App. B) made into one convex set: the
    line ``phi_b = slope * phi_a`` through the centreline point, amplitudes
    uncapped, drawn inside the plotted square ``[-pi, pi]^2`` about it.
    ``half`` = +1 takes the ``phi_a >= 0`` half, -1 the other.

    Returns
    -------
    ndarray (k, 2), rad

    Examples
    --------
    >>> wedge_region(2.0).round(3).tolist()
    [[0.0, 0.0], [3.142, 0.0], [3.142, 3.142], [1.571, 3.142]]
    """
    g = float(slope)
    lo = float(low_slope)
    if not (math.isfinite(g) and math.isfinite(lo) and 0 <= lo <= g):
        raise ValueError(f"slopes low_slope={low_slope!r}, slope={slope!r} must satisfy 0 <= low_slope <= slope")

    def edge(s):
        return (_PI, s * _PI) if s <= 1 else (_PI / s, _PI)

    pts = [(0.0, 0.0), edge(lo)]
    if lo < 1 < g:
        pts.append((_PI, _PI))
    pts.append(edge(g))
    cx, cy = centre
    return _hull([(cx + half * x, cy + half * y) for x, y in pts])


def boundary_sets(design=None, *, kind: str = "horizontal", ratio: float = 1.0, a_max: float | None = None,
                  front_larger_reverse: bool = False) -> list[tuple[str, np.ndarray]]:
    """Angles a pair can hold at a cycle boundary (``cos(wt) = 1``), as a list of convex pieces.

    A boat on ``phi0 = 0`` sits at ``A`` in ``[0, a_max]``, one on ``pi`` at
    ``pi - A``.  A horizontal (or diagonal) pair's boats choose independently:
    four rectangles.  A column pair shares ``phi0`` (claim A) and its
    amplitudes lie in the fan (:func:`column_regions`): two triangles.

    Returns
    -------
    list of (label, vertices (k, 2) rad)
    """
    design = _check_design(design)
    amax = _check_amax(design, a_max)
    if kind == "vertical":
        r = _check_ratio(ratio)
        t0 = _fan(amax, r, False)
        tpi_off = _fan(amax, r, front_larger_reverse)
        return [
            ("column phi0=0", _hull(t0)),
            ("column phi0=pi", _hull([(_PI - u, _PI - v) for u, v in tpi_off])),
        ]
    if kind not in ("horizontal", "diagonal-right", "diagonal-left"):
        raise ValueError(f"kind={kind!r} must be a pair name")
    seg = {0.0: (0.0, amax), _PI: (_PI - amax, _PI)}
    out = []
    for p0a in (0.0, _PI):
        for p0b in (0.0, _PI):
            (a0, a1), (b0, b1) = seg[p0a], seg[p0b]
            out.append((f"phi0=({_pname(p0a)}, {_pname(p0b)})", _hull([(a0, b0), (a1, b0), (a1, b1), (a0, b1)])))
    return out


def transition_regions(design=None, *, kind: str = "horizontal", transition: str = "synchronized",
                       ratio: float = 1.0, a_max: float | None = None,
                       front_larger_reverse: bool = False) -> list[dict]:
    """Every angle a cycle-boundary jump of one pair can pass through, as convex regions.

    Between boundary sets ``S_i`` and ``S_j`` (see :func:`boundary_sets`),
    ``synchronized`` jumps (both motors slew linearly over the same interval)
    sweep the segments from ``S_i`` to ``S_j``, whose union is the convex hull
    of ``S_i`` and ``S_j``; ``independent`` jumps (any timing) sweep the
    rectangles spanned by a point of each, whose union is the bounding box of
    ``S_i`` and ``S_j``.  All ordered choices ``i <= j`` are returned (the
    sets do not depend on the direction of the jump).

    Returns
    -------
    list of dict with ``label`` and ``vertices`` (k <= 8, 2), rad

    Examples
    --------
    >>> len(transition_regions(kind="horizontal")), len(transition_regions(kind="vertical", ratio=1.4))
    (10, 3)
    """
    if transition not in ("synchronized", "independent"):
        raise ValueError(f"transition={transition!r} is unknown; use 'synchronized' or 'independent'")
    sets = boundary_sets(design, kind=kind, ratio=ratio, a_max=a_max, front_larger_reverse=front_larger_reverse)
    out = []
    for i in range(len(sets)):
        for j in range(i, len(sets)):
            (li, si), (lj, sj) = sets[i], sets[j]
            pts = np.vstack([si, sj])
            verts = _hull(pts) if transition == "synchronized" else _bbox(pts)
            out.append({"label": f"{li} -> {lj}", "vertices": verts, "from": li, "to": lj})
    return out


# ---------------------------------------------------------------------- checks
def _check_regions(design, kind, regions, *, margin, tol, max_evaluations=400_000):
    """region_min over each region; the least lower bound, the least found value and its region."""
    results = []
    for reg in regions:
        res = region_min(design, kind, reg["vertices"], margin=margin, tol=tol, max_evaluations=max_evaluations)
        results.append((reg, res))
    worst_lb = min(results, key=lambda t: t[1].lower_bound)
    worst_found = min(results, key=lambda t: t[1].least_found)
    holds = all(r.status == "safe" for _, r in results)
    return holds, worst_lb[1].lower_bound, worst_found, results


def _region_rows(results) -> list[dict]:
    return [
        {
            "region": reg["label"],
            "vertices_rad": np.round(reg["vertices"], 12).tolist(),
            "status": res.status,
            "lower_bound_m": _num(res.lower_bound),
            "least_found_m": _num(res.least_found),
            "witness_rad": [float(res.witness[0]), float(res.witness[1])],
        }
        for reg, res in results
    ]


def _motion_h(reg: dict, a: float, b: float) -> dict:
    """Read a point of a horizontal region as amplitudes and phase of one cycle."""
    p0a, p0b = reg["phi0"]
    sa, sb = math.cos(p0a), math.cos(p0b)
    u, v = (a - p0a) * sa, (b - p0b) * sb
    return {
        "phi0_rad": [p0a, p0b],
        "amplitudes_rad": [abs(u), abs(v)],
        "cos_wt": 1.0 if reg["half"] > 0 else -1.0,
        "reading": "the pair reaches these angles with these amplitudes at the given cos(wt) (1: cycle boundary)",
    }


def obligation_h(design=None, *, margin: float = 0.0, tol: float = 1e-6) -> ObligationResult:
    """Claim H (Thm 1, horizontal): side-by-side neighbours never touch.

    Checks the eight regions of :func:`horizontal_regions` (every centreline
    choice, every amplitude pair in ``[0, A_max]``, the whole cycle).

    Parameters
    ----------
    design : TailDesign or None
    margin : float, m
    tol : float, m
        The reported lower bound is within ``tol`` of the least value found.

    Examples
    --------
    >>> r = obligation_h(tol=1e-4)
    >>> r.holds, round(r.least_found_m * 1000, 1)
    (True, 4.9)
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    tol = _check_tol(tol)
    regs = horizontal_regions(design)
    holds, lb, (wreg, wres), results = _check_regions(design, "horizontal", regs, margin=margin, tol=tol)
    a, b = wres.witness
    return ObligationResult(
        id="H",
        claim=(
            "Side-by-side (horizontal) neighbours never touch while phase-locked with phi0 in {0, pi}, for every "
            f"choice of centrelines and every amplitudes in [0, {design.amplitude_max:g}] rad, over the whole cycle."
        ),
        holds=holds,
        safety=True,
        proven=True,
        min_clearance_m=lb,
        least_found_m=wres.least_found,
        witness=_witness(design, "horizontal", wres, wreg["label"], _motion_h(wreg, a, b)),
        method="region_min (branch and bound) over 8 squares: 4 centreline pairs x 2 half-cycles",
        bound=_bound(design, margin, tol, lb),
        details={"regions": _region_rows(results)},
        seconds=time.perf_counter() - t0,
    )


def wake_ratios(design=None, *, k_max: int | None = None) -> list[dict]:
    """The amplitude ratios a column pair can have, per wake position k >= 2.

    For each ``k``: the design's tabulated ``gamma(k)`` (what the paper's
    Thm 1 checks) and the controller's ratio ``alpha(k-1) / alpha(k)`` (what
    the amplitude rule actually produces; the ``thrust`` rule produces ratios
    between 1 and it).  ``k`` runs to one past the longer table, so the
    hold-last rule beyond the table shows.

    Returns
    -------
    list of dict with ``k``, ``gamma_table``, ``alpha_ratio``

    Examples
    --------
    >>> [round(w["alpha_ratio"], 4) for w in wake_ratios()]
    [1.3889, 1.0746, 1.0]
    """
    design = _check_design(design)
    kmax = max(len(design.alpha), len(design.gamma)) + 1 if k_max is None else int(k_max)
    if kmax < 2:
        raise ValueError(f"k_max={k_max!r} must be >= 2")
    return [
        {"k": k, "gamma_table": design.gamma_of(k), "alpha_ratio": design.alpha_of(k - 1) / design.alpha_of(k)}
        for k in range(2, kmax + 1)
    ]


def _ratio_cases(design: TailDesign) -> list[dict]:
    """Distinct (ratio, source) cases for V and X: table gammas and controller ratios."""
    cases: dict[float, dict] = {}
    for w in wake_ratios(design):
        for src, key in (("table gamma", "gamma_table"), ("controller alpha(k-1)/alpha(k)", "alpha_ratio")):
            r = float(w[key])
            c = cases.setdefault(r, {"ratio": r, "sources": []})
            c["sources"].append(f"{src}, k={w['k']}")
    return sorted(cases.values(), key=lambda c: -c["ratio"])


def obligation_v(design=None, *, margin: float = 0.0, tol: float = 1e-6, front_larger_reverse: bool = False,
                 obligation_id: str = "V") -> ObligationResult:
    """Claim V (Thm 1, vertical): column neighbours never touch, given the design's gamma values.

    For every ratio the pair can have — each tabulated ``gamma(k)`` and each
    controller ratio ``alpha(k-1)/alpha(k)`` — and both shared centrelines,
    checks the fan of :func:`column_regions`.

    Parameters
    ----------
    design : TailDesign or None
    margin, tol : float, m
    front_larger_reverse : bool
        Use the reversed wake ordering for ``phi0 = pi`` (claim R).
    obligation_id : str
        Label of the result (``"V"``; :func:`obligation_r` reuses this check).

    Examples
    --------
    >>> r = obligation_v(tol=1e-4)
    >>> r.holds, round(r.least_found_m * 1000, 1)
    (True, 17.6)
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    tol = _check_tol(tol)
    rows = []
    all_results = []
    holds = True
    for case in _ratio_cases(design):
        regs = column_regions(design, case["ratio"], phi0=0.0)
        regs += column_regions(design, case["ratio"], phi0=_PI, front_larger=front_larger_reverse)
        h, lb, (wreg, wres), results = _check_regions(design, "vertical", regs, margin=margin, tol=tol)
        holds &= h
        all_results.extend((reg, res, case) for reg, res in results)
        rows.append(
            {
                "ratio": case["ratio"],
                "sources": case["sources"],
                "holds": h,
                "lower_bound_m": _num(lb),
                "least_found_m": _num(wres.least_found),
                "witness_rad": list(wres.witness),
            }
        )
    reg, res, case = min(all_results, key=lambda t: t[1].least_found)
    lb = min(t[1].lower_bound for t in all_results)
    p0 = reg["phi0"][0]
    u, v = (res.witness[0] - p0) * math.cos(p0), (res.witness[1] - p0) * math.cos(p0)
    extra = {
        "phi0_rad": p0,
        "amplitudes_rad": {"front": abs(u), "rear": abs(v)},
        "ratio": case["ratio"],
        "sources": case["sources"],
        "cos_wt": 1.0 if reg["half"] > 0 else -1.0,
    }
    where = "reverse columns with the front boat's amplitude the larger" if front_larger_reverse else "the paper's ordering"
    return ObligationResult(
        id=obligation_id,
        claim=(
            "Column (vertical) neighbours, sharing phi0, never touch when the rear amplitude is up to gamma times "
            f"the front one (both capped at {design.amplitude_max:g} rad), for every tabulated gamma(k) and every "
            f"ratio alpha(k-1)/alpha(k) the controller produces ({where})."
        ),
        holds=holds,
        safety=obligation_id == "V",
        proven=True,
        min_clearance_m=lb,
        least_found_m=res.least_found,
        witness=_witness(design, "vertical", res, reg["label"], extra),
        method="region_min over the fan (2 triangles per centreline) for each distinct ratio",
        bound=_bound(design, margin, tol, lb),
        details={"ratios": rows},
        seconds=time.perf_counter() - t0,
    )


# Per-step kernel budget of the bisection: a step that cannot decide within it counts as a contact,
# which only moves the bracket down (the safe end stays proven); it bounds the cost of steps whose
# trajectories graze the collision set at micrometres.
_BISECT_EVALS = 20_000


def _fan_piece(a_max: float, lo: float, hi: float, front_larger: bool) -> list[tuple[float, float]]:
    """Offsets swept by column trajectories whose ratio lies in [lo, hi] (lo >= 1): a thin triangle."""
    if front_larger:
        return [(0.0, 0.0), (a_max, a_max / lo), (a_max, a_max / hi)]
    return [(0.0, 0.0), (a_max / lo, a_max), (a_max / hi, a_max)]


def _fan_safe(design, lo, hi, a_max, margin, centres, front_larger=False):
    """Are all column trajectories with ratios in [lo, hi] (and their mirror halves) clear of the margin?"""
    for p0 in centres:
        s = 1.0 if p0 == 0.0 else -1.0
        tri = _fan_piece(a_max, lo, hi, front_larger and p0 == _PI)
        for half in (1, -1):
            reg = _hull([(p0 + s * half * u, p0 + s * half * v) for u, v in tri])
            r = region_min(design, "vertical", reg, margin=margin, tol=math.inf, stop_at_witness=True,
                           max_evaluations=_BISECT_EVALS)
            if r.status != "safe":
                return False, r
    return True, None


def _wedge_safe(design, lo, hi, margin, centre):
    for half in (1, -1):
        reg = wedge_region(hi, centre=centre, half=half, low_slope=lo)
        r = region_min(design, "vertical", reg, margin=margin, tol=math.inf, stop_at_witness=True,
                       max_evaluations=_BISECT_EVALS)
        if r.status != "safe":
            return False, r
    return True, None


def _first_contact(piece_safe, start: float, upper: float, precision: float):
    """Least ratio at which the trajectories first touch, given piece_safe(lo, hi) for the ratios in [lo, hi].

    The union of trajectories up to a ratio grows with it, so the predicate is
    monotone; each step only checks the new sliver [lo, mid] (the part up to
    lo is already proven), which keeps the regions thin.
    """
    ok, r = piece_safe(start, start)
    if not ok:
        return None, [None, start], r, True
    ok, r = piece_safe(start, upper)
    if ok:
        return None, [upper, None], None, False
    lo, hi, w = start, upper, r
    while hi - lo > precision:
        mid = 0.5 * (lo + hi)
        ok, r = piece_safe(lo, mid)
        if ok:
            lo = mid
        else:
            hi, w = mid, r
    return lo, [lo, hi], w, False


def gamma_max(design=None, *, margin: float = 0.0, capped: bool = True, precision: float = 1e-4,
              upper: float = 64.0, centre: str = "forward", front_larger_reverse: bool = False) -> dict:
    """The least wake ratio at which a column pair first touches, by bisection.

    Parameters
    ----------
    design : TailDesign or None
    margin : float, m
    capped : bool
        True: the fan of :func:`column_regions` (both amplitudes clipped to
        ``A_max``), both centrelines.  False: the paper's construction, the
        union of lines through the centreline point with slopes from the
        start value up to gamma, uncapped, inside the square of half-side pi
        (:func:`wedge_region`).
    precision : float
        Width of the final bracket.
    upper : float
        Largest ratio searched; if even it is safe the result is ``None``
        (no ratio up to ``upper`` makes the pair touch).
    centre : {"forward", "reverse"}
        Uncapped only: the centreline point (0, 0) (the paper's figure, slopes
        from 0) or (pi, pi) (slopes from 1).
    front_larger_reverse : bool
        Capped only: the front boat of a reverse column has the larger
        amplitude (claim R).

    Returns
    -------
    dict
        ``gamma_max`` (the certified-safe end of the bracket, or None),
        ``bracket`` [safe, first unsafe-or-undecided], ``precision``,
        ``touches_at_start``, ``witness_rad`` (first contact at the upper end)
        and ``method``.  Every ratio up to ``bracket[0]`` is proven safe; at
        ``bracket[1]`` the kernel found a contact (or could not decide).

    Examples
    --------
    >>> g = gamma_max(capped=False, precision=1e-2)
    >>> 2.1 < g["gamma_max"] < 2.3
    True
    """
    design = _check_design(design)
    margin = _check_margin(margin)
    if isinstance(precision, bool) or not isinstance(precision, (int, float)) or not 0 < precision < 1:
        raise ValueError(f"precision={precision!r} must be in (0, 1)")
    if centre not in ("forward", "reverse"):
        raise ValueError(f"centre={centre!r} must be 'forward' or 'reverse'")
    a_max = design.amplitude_max
    if capped:
        def piece(lo, hi):
            return _fan_safe(design, lo, hi, a_max, margin, (0.0, _PI), front_larger_reverse)
        start = 1.0
        how = "fan: triangles (0,0),(A/g,A),(A,A) and mirror about each centreline, A = A_max"
    else:
        c = (0.0, 0.0) if centre == "forward" else (_PI, _PI)
        start = 0.0 if centre == "forward" else 1.0

        def piece(lo, hi):
            return _wedge_safe(design, lo, hi, margin, c)
        how = (f"wedge: lines through ({'0, 0' if centre == 'forward' else 'pi, pi'}) with slopes in [{start:g}, g], "
               "amplitudes uncapped, inside the square of half-side pi")
    g, bracket, w, at_start = _first_contact(piece, start, float(upper), float(precision))
    out = {"gamma_max": g, "bracket": bracket, "precision": precision, "method": how,
           "touches_at_start": at_start, "witness_rad": None if w is None else [float(v) for v in w.witness],
           "witness_status": None if w is None else w.status}
    if g is None and not at_start:
        out["note"] = f"no contact up to ratio {upper:g}"
    return out


def obligation_b(design=None, *, margin: float = 0.0, precision: float = 1e-4) -> ObligationResult:
    """Claim B (App. B): gamma_max, uncapped and capped, and every gamma in use below it.

    Examples
    --------
    >>> r = obligation_b(precision=1e-2)
    >>> r.holds, round(r.details["gamma_max"]["capped"], 1)
    (True, 2.8)
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    unc = gamma_max(design, margin=margin, capped=False, precision=precision)
    unc_rev = gamma_max(design, margin=margin, capped=False, precision=precision, centre="reverse")
    cap = gamma_max(design, margin=margin, capped=True, precision=precision)
    used = _ratio_cases(design)
    g_used = max(c["ratio"] for c in used)
    g_cap = cap["gamma_max"]
    capped_bracket_hi = cap["bracket"][1]
    holds = cap["touches_at_start"] is False and (g_cap is None or g_used < g_cap)
    findings = []
    gu = unc["gamma_max"]
    if gu is not None and abs(gu - PAPER_GAMMA_MAX) > max(precision, 0.05):
        # what margin reproduces the paper's number: the least clearance over the wedge up to 1.9
        reg_min = min(
            region_min(design, "vertical", wedge_region(PAPER_GAMMA_MAX, half=h), tol=1e-6).lower_bound for h in (1, -1)
        )
        findings.append(
            Finding(
                "B",
                f"gamma_max for the paper's construction is {gu:.4f} (margin {margin * 1000:g} mm), not about "
                f"{PAPER_GAMMA_MAX}: at slope {PAPER_GAMMA_MAX} the lines still clear by {reg_min * 1000:.2f} mm, so the "
                f"paper's value is conservative (it matches a margin of about {reg_min * 1000:.1f} mm). With the "
                f"amplitude cap the first contact moves to gamma = "
                f"{'none' if g_cap is None else f'{g_cap:.4f}'}.",
                {"gamma_max_uncapped": gu, "gamma_max_capped": g_cap, "paper_gamma_max": PAPER_GAMMA_MAX,
                 "clearance_at_paper_gamma_m": reg_min, "witness_uncapped_rad": unc["witness_rad"]},
            )
        )
    if unc_rev["touches_at_start"]:
        findings.append(
            Finding(
                "B",
                "The paper's construction assumes the centreline point (0, 0). About the reverse centreline (pi, pi) "
                "the uncapped lines touch at every slope >= 1: amplitudes near pi bring the front tail back to 0 "
                "while the rear one points forward. Only the amplitude cap keeps reverse columns safe.",
                {"witness_rad": unc_rev["witness_rad"]},
            )
        )
    elif unc_rev["gamma_max"] is not None and gu is not None and unc_rev["gamma_max"] < gu - precision:
        findings.append(
            Finding(
                "B",
                f"About the reverse centreline (pi, pi) the paper's uncapped construction first touches at gamma = "
                f"{unc_rev['gamma_max']:.4f}, below the forward value {gu:.4f}.",
                {"gamma_max_uncapped_reverse": unc_rev["gamma_max"], "witness_rad": unc_rev["witness_rad"]},
            )
        )
    w = None
    if cap["witness_rad"] is not None:
        a, b = cap["witness_rad"]
        w = {"pair": "vertical", "region": f"fan at ratio {capped_bracket_hi:.6g}", "phi_a_rad": a, "phi_b_rad": b,
             "clearance_m": float(signed_clearance(design, "vertical", a, b)),
             "clearance_reference_m": _reference(design, "vertical", a, b)}
    return ObligationResult(
        id="B",
        claim=(
            "A column pair's phase trajectories are lines of slope gamma through the centreline point; they first "
            "touch the collision set at gamma_max, and every gamma the design uses is below it."
        ),
        holds=holds,
        safety=True,
        proven=True,
        min_clearance_m=None,
        least_found_m=None,
        witness=w,
        method=f"bisection to precision {precision:g} on convex unions of trajectories (region_min, stop at witness)",
        bound=_bound(design, margin, math.inf, None),
        details={
            "gamma_max": {"uncapped": gu, "capped": g_cap, "uncapped_reverse": unc_rev["gamma_max"]},
            "uncapped": unc,
            "uncapped_reverse": unc_rev,
            "capped": cap,
            "largest_ratio_in_use": g_used,
            "ratios_in_use": used,
            "paper_gamma_max": PAPER_GAMMA_MAX,
        },
        findings=tuple(findings),
        seconds=time.perf_counter() - t0,
    )


def obligation_d(design=None, *, margin: float = 0.0, tol: float = 1e-6) -> ObligationResult:
    """Claim D: diagonal neighbours cannot touch, at any angles.

    The bound ``2 sqrt(2) r_t - 2 r_max`` settles it when it exceeds the
    margin; otherwise both diagonal kinds are checked over the whole torus
    ``[-pi, pi]^2``.

    Examples
    --------
    >>> r = obligation_d()
    >>> r.holds, r.method.startswith("bound")
    (True, True)
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    tol = _check_tol(tol)
    db = diagonal_bound(design, margin=margin)
    claim = "Diagonal neighbours cannot touch at any pair of motor angles."
    if db["holds"]:
        return ObligationResult(
            id="D", claim=claim, holds=True, safety=True, proven=True,
            min_clearance_m=db["bound_m"], least_found_m=None, witness=None,
            method="bound: 2 sqrt(2) r_t - 2 r_max (each outline lies in its disc of radius r_max)",
            bound={**_bound(design, margin, math.inf, db["bound_m"]), "statement": "exact: discs of radius r_max apart"},
            details={"diagonal_bound_m": db["bound_m"]},
            seconds=time.perf_counter() - t0,
        )
    square = {"label": "all angles [-pi, pi]^2", "vertices": _hull([(-_PI, -_PI), (_PI, -_PI), (_PI, _PI), (-_PI, _PI)])}
    results = []
    for kind in ("diagonal-right", "diagonal-left"):
        res = region_min(design, kind, square["vertices"], margin=margin, tol=tol, max_evaluations=1_000_000)
        results.append((kind, res))
    kind, res = min(results, key=lambda t: t[1].least_found)
    lb = min(r.lower_bound for _, r in results)
    holds = all(r.status == "safe" for _, r in results)
    return ObligationResult(
        id="D", claim=claim, holds=holds, safety=True, proven=True,
        min_clearance_m=lb, least_found_m=res.least_found,
        witness=_witness(design, kind, res, square["label"]),
        method="region_min over the whole torus for both diagonal kinds (the disc bound did not settle it)",
        bound=_bound(design, margin, tol, lb),
        details={"diagonal_bound_m": db["bound_m"],
                 "kinds": [{"pair": k, "status": r.status, "lower_bound_m": _num(r.lower_bound),
                            "least_found_m": _num(r.least_found), "witness_rad": list(r.witness)} for k, r in results]},
        seconds=time.perf_counter() - t0,
    )


def obligation_k(design=None, *, rel_tol: float = 0.01) -> ObligationResult:
    """Claim K: the wake tables agree, ``gamma(k) = alpha(k-1) / alpha(k)`` within ``rel_tol``.

    Examples
    --------
    >>> r = obligation_k()
    >>> r.holds, [round(f.data["relative_difference"], 3) for f in r.findings]
    (False, [0.073, 0.07])
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    if isinstance(rel_tol, bool) or not isinstance(rel_tol, (int, float)) or not rel_tol >= 0:
        raise ValueError(f"rel_tol={rel_tol!r} must be a number >= 0")
    rows, findings = [], []
    n_table = max(len(design.alpha), len(design.gamma))
    for w in wake_ratios(design):
        rel = abs(w["gamma_table"] - w["alpha_ratio"]) / w["alpha_ratio"]
        ok = rel <= rel_tol
        rows.append({**w, "relative_difference": rel, "agrees": ok, "beyond_table": w["k"] > n_table})
        if not ok:
            beyond = " (beyond the table, by the hold-last rule)" if w["k"] > n_table else ""
            findings.append(
                Finding(
                    "K",
                    f"gamma({w['k']}) = {w['gamma_table']:g}{beyond} but alpha({w['k'] - 1})/alpha({w['k']}) = "
                    f"{w['alpha_ratio']:.4f}: they differ by {rel * 100:.1f} %. The controller scales amplitudes by "
                    "1/alpha, so the ratio it produces is the alpha ratio; V is checked for both.",
                    {"k": w["k"], "gamma_table": w["gamma_table"], "alpha_ratio": w["alpha_ratio"],
                     "relative_difference": rel},
                )
            )
    return ObligationResult(
        id="K",
        claim="The wake compensation factors are the ratios of the thrust proportions: gamma(k) = alpha(k-1)/alpha(k).",
        holds=not findings, safety=False, proven=True,
        min_clearance_m=None, least_found_m=None, witness=None,
        method=f"arithmetic on the design's tables, relative tolerance {rel_tol:g}",
        bound={"relative_tolerance": rel_tol},
        details={"table": rows},
        findings=tuple(findings),
        seconds=time.perf_counter() - t0,
    )


def _adversarial_wrenches(lattice: Lattice, design: TailDesign, n_random: int, rng) -> list[np.ndarray]:
    """Wrenches that stress equal-force bits: random scales, and ones that zero or nearly zero a column's force."""
    f_ref = design.thrust_slope * (design.amplitude_max - design.amplitude_deadzone)
    xs = sorted({float(v) for v in lattice.x})
    n = float(lattice.n)
    sx = math.fsum(lattice.x)
    sxx = math.fsum(float(v) * float(v) for v in lattice.x)
    out = []
    for e in (-300, -12, -3, 0, 3, 100):
        for _ in range(max(1, n_random // 6)):
            out.append(rng.standard_normal(2) * f_ref * 10.0**e)
    for x0 in xs:
        # the force line through zero at this column: f(x) = c (x - x0); wrench b = P P^T (a, c)
        for c in (1.0, -1.0, 1e-3, 0.37):
            a = -c * x0
            out.append(np.array([n * a + sx * c, sx * a + sxx * c]))
            out.append(np.array([n * a + sx * c, np.nextafter(sx * a + sxx * c, np.inf)]))
    out.append(np.array([0.0, 0.0]))
    out.append(np.array([-0.0, 0.0]))
    out.append(np.array([5e-324, -5e-324]))
    return out


def obligation_a(design=None, lattices: Iterable[Lattice] | None = None, *, n_random: int = 60,
                 seed: int = 0) -> ObligationResult:
    """Claim A (App. A): equal ``x_i`` gives equal ``f_i`` — in floating point, as the allocation code computes it.

    For every lattice, over adversarial wrenches (random at scales from
    1e-300 to 1e100 of the actuator force, wrenches that put a column's force
    exactly at zero or one ulp off it, signed zeros, subnormals), checks that
    the boats of each column get bitwise-identical forces and the same
    centreline.  Sampled, not proven: the proof is the code's structure (one
    expression ``a + c x_i`` per boat with the column's one float ``x``).

    Examples
    --------
    >>> obligation_a(lattices=[Lattice.from_file("L")], n_random=12).holds
    True
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    if lattices is None:
        from .lattice import PAPER_CONFIGS
        lattices = [Lattice.from_file(n, design=design) for n in PAPER_CONFIGS]
    rng = np.random.default_rng(seed)
    checked = 0
    n_lat = 0
    witness = None
    for lat in lattices:
        if not isinstance(lat, Lattice):
            raise ValueError(f"lattices contains {lat!r}; expected Lattice objects")
        if not lat.controllable:
            continue
        n_lat += 1
        cols = [np.array([lat.index_of(b) for b in col]) for col in lat.columns if len(col) > 1]
        if not cols:
            continue
        for w in _adversarial_wrenches(lat, design, n_random, rng):
            try:
                f = allocate(lat, w)
            except ValueError:
                continue  # a wrench whose forces overflow is refused, never allocated
            phi0, _ = amplitudes_for_forces(lat, design, f)
            checked += 1
            bits = f.view(np.int64)
            for idx in cols:
                if len(set(bits[idx].tolist())) > 1 or len(set(phi0[idx].tolist())) > 1:
                    witness = {"configuration": lat.name or lat.to_ascii(), "ascii": lat.to_ascii(),
                               "wrench": [float(w[0]), float(w[1])],
                               "column_ids": [lat.ids[i] for i in idx],
                               "forces_n": [float(v) for v in f[idx]], "phi0_rad": [float(v) for v in phi0[idx]]}
                    break
            if witness:
                break
        if witness:
            break
    holds = witness is None
    findings = ()
    if not holds:
        findings = (Finding("A", "boats of one column got different force bits or centrelines", witness),)
    return ObligationResult(
        id="A",
        claim="Boats with equal x (one column) get equal forces, hence equal phi0, for every wrench, as computed.",
        holds=holds, safety=True, proven=False,
        min_clearance_m=None, least_found_m=None, witness=witness,
        method=(f"sampled: {checked} (configuration, wrench) allocations over {n_lat} configurations, bitwise "
                f"comparison per column (seed {seed})"),
        bound={"statement": "sampled; the argument is allocate()'s single expression a + c*x_i per boat"},
        details={"allocations_checked": checked, "configurations": n_lat, "seed": seed},
        findings=findings,
        seconds=time.perf_counter() - t0,
    )


def _x_cases(design: TailDesign, transition: str, margin: float, tol: float, front_larger_reverse: bool = False):
    rows, worst = [], None
    holds = True
    lb_min = math.inf
    cases = [("horizontal", None)] + [("vertical", c) for c in _ratio_cases(design)]
    for kind, case in cases:
        ratio = 1.0 if case is None else case["ratio"]
        regs = transition_regions(design, kind=kind, transition=transition, ratio=ratio,
                                  front_larger_reverse=front_larger_reverse)
        h, lb, (wreg, wres), results = _check_regions(design, kind, regs, margin=margin, tol=tol)
        holds &= h
        lb_min = min(lb_min, lb)
        for reg, res in results:
            if worst is None or res.least_found < worst[2].least_found:
                worst = (kind, reg, res, case)
        rows.append({"pair": kind, "ratio": None if case is None else ratio,
                     "sources": None if case is None else case["sources"], "holds": h,
                     "lower_bound_m": _num(lb), "least_found_m": _num(wres.least_found),
                     "regions": _region_rows(results)})
    return holds, lb_min, worst, rows


def obligation_x(design=None, *, margin: float = 0.0, transition: str = "synchronized", tol: float = 1e-5,
                 counterexample=None) -> ObligationResult:
    """Claim X (beyond the paper): cycle-boundary jumps are collision-free under the declared motor model.

    Checks :func:`transition_regions` for horizontal pairs and for column
    pairs at every ratio in use, under ``transition`` (the verdict) and under
    the other model (a hazard there is a finding).  Diagonal pairs are
    covered by D.

    Parameters
    ----------
    design : TailDesign or None
    margin, tol : float, m
    transition : {"synchronized", "independent"}
    counterexample : callable or None
        ``counterexample(model) -> dict or None``: a concrete reachable jump
        (configuration, commands, angles, clearance) to attach to a hazard;
        :func:`~modboat_verify.certification.certify` passes one from its sweep.

    Examples
    --------
    >>> r = obligation_x(tol=1e-3)
    >>> r.holds, [f.id for f in r.findings]
    (True, ['X'])
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    tol = _check_tol(tol)
    if transition not in ("synchronized", "independent"):
        raise ValueError(f"transition={transition!r} is unknown; use 'synchronized' or 'independent'")
    other = "independent" if transition == "synchronized" else "synchronized"
    holds, lb, worst, rows = _x_cases(design, transition, margin, tol)
    o_holds, o_lb, o_worst, o_rows = _x_cases(design, other, margin, tol)
    kind, reg, res, case = worst
    findings = []
    if not o_holds:
        ok, oreg, ores, ocase = o_worst
        data = {"transition": other, "pair": ok, "region": oreg["label"],
                "phi_a_rad": ores.witness[0], "phi_b_rad": ores.witness[1],
                "clearance_m": float(signed_clearance(design, ok, *ores.witness)),
                "clearance_reference_m": _reference(design, ok, *ores.witness)}
        concrete = ""
        if counterexample is not None:
            ce = counterexample(other)
            if ce:
                data["counterexample"] = ce
                concrete = (f" Reached by the controller: configuration {ce['configuration']!r}, pair "
                            f"{ce['pair'][0]} {ce['pair'][1]}-{ce['pair'][2]}, jump '{ce.get('jump')}', clearance "
                            f"{ce['clearance_m'] * 1000:.2f} mm at ({ce['phi_a_rad']:.3f}, {ce['phi_b_rad']:.3f}) rad.")
        findings.append(
            Finding(
                "X",
                f"Under the '{other}' motor model a cycle-boundary jump can make {ok} neighbours touch "
                f"({oreg['label']}; least clearance {ores.least_found * 1000:.2f} mm at angles "
                f"({ores.witness[0]:.3f}, {ores.witness[1]:.3f}) rad).{concrete} The paper's proof covers only "
                "motion within a cycle; the jump between cycles needs the motors to slew together.",
                data,
            )
        )
    if not holds:
        data = {"transition": transition, "pair": kind, "region": reg["label"]}
        if counterexample is not None:
            ce = counterexample(transition)
            if ce:
                data["counterexample"] = ce
        findings.append(Finding("X", f"Under the declared '{transition}' model a cycle-boundary jump can make "
                                     f"{kind} neighbours touch ({reg['label']}).", data))
    return ObligationResult(
        id="X",
        claim=(f"The jump from one cycle's end to the next cycle's start never makes neighbours touch, for any "
               f"reachable pair of consecutive commands, with motors '{transition}'."),
        holds=holds, safety=True, proven=True,
        min_clearance_m=lb, least_found_m=res.least_found,
        witness=_witness(design, kind, res, reg["label"], {"transition": transition}),
        method=("region_min over convex hulls (synchronized) or bounding boxes (independent) of pairs of "
                "cycle-boundary sets, horizontal and column pairs, every ratio in use"),
        bound=_bound(design, margin, tol, lb),
        details={"transition": transition, "cases": rows,
                 "other_model": {"transition": other, "holds": o_holds, "lower_bound_m": _num(o_lb), "cases": o_rows}},
        findings=tuple(findings),
        seconds=time.perf_counter() - t0,
    )


def obligation_r(design=None, *, margin: float = 0.0, tol: float = 1e-6) -> ObligationResult:
    """Claim R (beyond the paper): reverse swimming and the wake order.

    The paper counts ``k`` from the front of the column even when a column
    swims in reverse (``phi0 = pi``), though the wake of a boat swimming
    backwards trails forward.  If ``gamma`` follows the direction of travel
    (controller ``wake_direction="travel"``) the front boat of a reverse
    column gets the larger amplitude.  This re-runs V (and the jumps of X
    under the synchronized model) with that ordering.

    Examples
    --------
    >>> r = obligation_r(tol=1e-4)
    >>> r.holds
    True
    """
    t0 = time.perf_counter()
    design = _check_design(design)
    margin = _check_margin(margin)
    tol = _check_tol(tol)
    v = obligation_v(design, margin=margin, tol=tol, front_larger_reverse=True, obligation_id="R")
    xh, xlb, xworst, xrows = _x_cases(design, "synchronized", margin, max(tol, 1e-5), front_larger_reverse=True)
    # first contact of reverse columns alone with the reversed ordering (forward columns are V's business)
    g_rev = _first_contact(
        lambda lo, hi: _fan_safe(design, lo, hi, design.amplitude_max, margin, (_PI,), True), 1.0, 64.0, 1e-4
    )[0]
    holds = v.holds and xh
    msg = (
        "In reverse (phi0 = pi) the paper still boosts the rear boats of a column, although a boat swimming "
        "backwards leaves its wake ahead of it, so it is the front boat that swims in the wake. "
    )
    if holds:
        msg += (f"If gamma follows the direction of travel, V still holds: least clearance "
                f"{v.min_clearance_m * 1000:.2f} mm (certified), and synchronized jumps stay safe "
                f"({xlb * 1000:.2f} mm).")
    else:
        msg += "If gamma follows the direction of travel, column pairs can touch: see the witness."
    if g_rev is not None:
        msg += f" With that ordering a reverse column first touches at ratio {g_rev:.4f}."
    finding = Finding("R", msg, {"v_travel_holds": v.holds, "v_travel_min_clearance_m": v.min_clearance_m,
                                 "x_travel_synchronized_holds": xh, "x_travel_min_clearance_m": xlb,
                                 "gamma_max_reverse_travel": g_rev, "witness": v.witness})
    return dataclasses.replace(
        v,
        claim=("With the wake order following the direction of travel (front boat boosted in reverse columns), "
               "column neighbours still never touch, within a cycle and across synchronized jumps."),
        holds=holds,
        safety=False,
        method=v.method + "; plus X's synchronized jump regions with the reversed ordering",
        details={**v.details, "x_synchronized": {"holds": xh, "lower_bound_m": _num(xlb), "cases": xrows},
                 "gamma_max_reverse_travel": g_rev},
        findings=(finding,),
        seconds=time.perf_counter() - t0,
    )
