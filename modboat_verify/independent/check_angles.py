"""The checker's own reading of a design and the sets of motor angles (regions) each obligation must cover.

Built here from the model alone (the outline's design sections, the pair
offsets, the amplitude cap, the wake tables, the motor model), never taken
from the proof: H's squares, V's fans, X's jump regions under each motor
model (the phase-locked bands among them), D's torus, B's fans and wedges,
R's travel-order fans and jumps.  :mod:`.check_proof` checks leaves against
them, :mod:`.check_tolerances` proves the phase-locked bands at other skews,
:mod:`.check_audit` builds a guard session's regions from the same pieces.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math

import numpy as np
import shapely

from ..errors import ProofError

__all__ = ["DesignReading", "read_design", "kind_cells", "required_regions", "b_regions", "b_brackets",
           "jump_cases", "phase_deviation", "B_CASES"]

_PI = math.pi
_KINDS = {"vertical": (0.0, -1.0), "horizontal": (1.0, 0.0), "diagonal-right": (1.0, -1.0),
          "diagonal-left": (-1.0, -1.0)}


def kind_cells(kind: str) -> tuple[float, float]:
    """Cell offset of a pair kind: the four neighbour kinds, or ``offset(+DC,-DR)`` (the checker's own reading)."""
    if kind in _KINDS:
        return _KINDS[kind]
    if isinstance(kind, str) and kind.startswith("offset(") and kind.endswith(")"):
        parts = kind[7:-1].split(",")
        try:
            dc, dr = (int(p) for p in parts)
        except ValueError:
            dc = dr = None
        if dc is not None and len(parts) == 2 and kind == f"offset({dc:+d},{dr:+d})" and (
                dr < 0 or (dr == 0 and dc > 0)) and (float(dc), float(dr)) not in _KINDS.values():
            return float(dc), float(dr)
    raise ProofError(f"pair kind {kind!r} is unknown to the checker")


# ---------------------------------------------------------------------- the design, read here
@dataclasses.dataclass(frozen=True)
class DesignReading:
    """What the checker reads from a design: the outline and what makes the regions."""

    knots: tuple
    r_t: float
    r_max: float
    a_max: float
    alpha: tuple
    gamma: tuple
    sha256: str
    #: phase-locked motors: (slew rate rad/s, start skew s, clock offset s, shortest period s); None otherwise
    skews: tuple | None = None

    @property
    def pitch(self) -> float:
        return 2.0 * self.r_t

    def offset(self, kind: str) -> tuple[float, float]:
        ux, uy = kind_cells(kind)
        return (ux * self.pitch + 0.0, uy * self.pitch + 0.0)

    def far_kinds(self, margin: float) -> dict:
        """Pair kinds beyond the four neighbours whose disc bound ``|offset| - 2 r_max`` is not above the margin.

        Enumerated here over every cell offset that could come so close (the
        second boat behind the first, or to its right), with the bound of each.
        """
        m = int(math.ceil((2.0 * self.r_max + margin) / self.pitch)) + 1
        out = {}
        for dr in range(0, -m - 1, -1):
            for dc in range(-m, m + 1):
                if not (dr < 0 or (dr == 0 and dc > 0)) or (float(dc), float(dr)) in _KINDS.values():
                    continue
                kind = f"offset({dc:+d},{dr:+d})"
                b = math.hypot(*self.offset(kind)) - 2.0 * self.r_max
                if not b > margin:
                    out[kind] = b
        return out

    def ratios(self) -> list[float]:
        """Amplitude ratios a column pair can have: table gamma(k) and alpha(k-1)/alpha(k), k >= 2, distinct."""
        kmax = max(len(self.alpha), len(self.gamma)) + 1
        g = lambda k: self.gamma[min(k, len(self.gamma)) - 1]  # noqa: E731 - hold-last
        a = lambda k: self.alpha[min(k, len(self.alpha)) - 1]  # noqa: E731
        vals = set()
        for k in range(2, kmax + 1):
            vals.add(float(g(k)))
            vals.add(float(a(k - 1) / a(k)))
        return sorted(vals, reverse=True)


def _num(section: str, key: str, v, positive=True) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (positive and v <= 0):
        raise ProofError(f"design [{section}] {key}={v!r} must be a positive finite number")
    return float(v)


def read_design(sections: dict) -> DesignReading:
    """The checker's own reading of design sections (as in a design file, or the proof's copy).

    Only ``[tail]``, ``[waveform] amplitude_max_rad`` and ``[wake]`` matter
    here; the hash is over every section given.

    Raises
    ------
    ProofError
        A missing section or key, an unknown profile, a non-positive radius.
    """
    if not isinstance(sections, dict):
        raise ProofError(f"design={sections!r} must be a table of sections")
    try:
        tail = sections["tail"]
        wave = sections["waveform"]
        wake = sections["wake"]
    except KeyError as exc:
        raise ProofError(f"design has no [{exc.args[0]}] section") from None
    r_t = _num("tail", "r_t", tail.get("r_t"))
    prof = tail.get("profile")
    if prof == "tent":
        r_p = _num("tail", "r_p", tail.get("r_p"), positive=False)
        th = _num("tail", "theta_w", tail.get("theta_w"))
        r_back = r_t + r_p * (1.0 - _PI / th)
        if not r_back > 0:
            raise ProofError(f"design [tail] gives radius {r_back!r} m opposite the tip; it must be positive")
        knots = ((-_PI, r_back), (0.0, r_t + r_p), (_PI, r_back))
    elif prof == "piecewise-linear":
        raw = tail.get("knots")
        if not isinstance(raw, list) or len(raw) < 2:
            raise ProofError(f"design [tail] knots={raw!r} must list at least two [delta_rad, r_m] pairs")
        knots = []
        for i, k in enumerate(raw):
            if not isinstance(k, (list, tuple)) or len(k) != 2:
                raise ProofError(f"design [tail] knots[{i}]={k!r} must be a pair [delta_rad, r_m]")
            d = k[0]
            if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d):
                raise ProofError(f"design [tail] knots[{i}].delta={d!r} must be a finite angle in rad")
            if abs(abs(d) - _PI) <= 1e-9:  # the design file's snap of +-pi
                d = math.copysign(_PI, d)
            knots.append((float(d), _num("tail", f"knots[{i}].r", k[1])))
        knots = tuple(knots)
    else:
        raise ProofError(f"design [tail] profile={prof!r} is unknown to the checker")
    a_max = _num("waveform", "amplitude_max_rad", wave.get("amplitude_max_rad"))
    alpha = wake.get("alpha")
    gamma = wake.get("gamma")
    for name, tab in (("alpha", alpha), ("gamma", gamma)):
        if not isinstance(tab, list) or not tab:
            raise ProofError(f"design [wake] {name}={tab!r} must be a non-empty list")
        for i, v in enumerate(tab):
            _num("wake", f"{name}[{i}]", v)
    if wake.get("beyond_table", "hold-last") != "hold-last":
        raise ProofError(f"design [wake] beyond_table={wake.get('beyond_table')!r} is unknown to the checker")
    skews = None
    motors = sections.get("motors")
    if isinstance(motors, dict) and motors.get("model") == "phase-locked":
        skews = (_num("motors", "slew_rate_rad_per_s", motors.get("slew_rate_rad_per_s")),
                 _num("motors", "start_skew_s", motors.get("start_skew_s"), positive=False),
                 _num("motors", "clock_offset_s", motors.get("clock_offset_s"), positive=False),
                 _num("waveform", "period_min_s", wave.get("period_min_s")))
        if min(skews[1], skews[2]) < 0:
            raise ProofError(f"design [motors] skews {skews[1:3]!r} must be >= 0 s")
    blob = json.dumps(sections, sort_keys=True, separators=(",", ":")).encode()
    return DesignReading(knots=knots, r_t=r_t, r_max=max(r for _, r in knots), a_max=a_max,
                         alpha=tuple(float(v) for v in alpha), gamma=tuple(float(v) for v in gamma),
                         sha256=hashlib.sha256(blob).hexdigest(), skews=skews)


# ---------------------------------------------------------------------- the regions, built here
def _poly(points):
    """Convex hull of points as a shapely geometry (polygon, segment or point)."""
    return shapely.multipoints(np.asarray(points, dtype=float)).convex_hull


def _fan(a_max: float, r: float) -> list:
    """Amplitude offsets (front u, rear v) of a column pair: u <= v <= r u (r >= 1), both <= a_max."""
    if r >= 1:
        return [(0.0, 0.0), (a_max / r, a_max), (a_max, a_max)]
    return [(0.0, 0.0), (a_max, r * a_max), (a_max, a_max)]


def _boundary_sets(d: DesignReading, kind: str, ratio: float, reverse: bool = False) -> list:
    """Where a pair can stand at a cycle boundary (cos(wt) = 1): phi0 + A cos(phi0), A in [0, A_max].

    ``reverse``: a reverse column's front boat has the larger amplitude (the wake order of travel, claim R).
    """
    A = d.a_max
    if kind == "vertical":  # a column shares phi0; its amplitudes lie in the fan
        f = _fan(A, ratio)
        back = _fan(A, 1.0 / ratio) if reverse else f
        return [("column phi0=0", f), ("column phi0=pi", [(_PI - u, _PI - v) for u, v in back])]
    seg = {0.0: (0.0, A), _PI: (_PI - A, _PI)}
    out = []
    for pa in (0.0, _PI):
        for pb in (0.0, _PI):
            (a0, a1), (b0, b1) = seg[pa], seg[pb]
            out.append((f"phi0=({_nm(pa)}, {_nm(pb)})", [(a0, b0), (a1, b0), (a1, b1), (a0, b1)]))
    return out


def _nm(p):
    return "0" if p == 0.0 else "pi"


def _wedge(g: float, centre: tuple, half: int, low: float):
    """The paper's construction: lines through ``centre`` with slopes in ``[low, g]``, inside the square of side pi.

    Built as the cone between the two slopes, cut by the square ``[0, pi]^2``
    (shapely), then placed at ``centre`` on the side ``half`` (+1 or -1).
    """
    cone = shapely.Polygon([(0.0, 0.0), (_PI, low * _PI), (_PI, g * _PI)]) if g > low else \
        shapely.LineString([(0.0, 0.0), (_PI, g * _PI)])
    w = cone.intersection(shapely.box(0.0, 0.0, _PI, _PI))
    pts = shapely.get_coordinates(w)
    cx, cy = centre
    return _poly([(cx + half * x, cy + half * y) for x, y in pts])


def _columns(d: DesignReading, r: float, reverse: bool) -> list:
    """Column fans of ratio ``r`` about both centrelines, both signs of c; ``reverse`` as in :func:`_boundary_sets`."""
    out = []
    for p0 in (0.0, _PI):
        s = math.cos(p0)
        rr = 1.0 / r if (reverse and p0 == _PI) else r
        for c in (1.0, -1.0):
            pts = [(p0 + s * c * u, p0 + s * c * v) for u, v in _fan(d.a_max, rr)]
            out.append(("vertical", f"ratio {r:.6g}, phi0={_nm(p0)}, c={'+' if c > 0 else '-'}", _poly(pts)))
    return out


def _halfspaces(points) -> tuple[np.ndarray, np.ndarray]:
    """``(G, h)`` with the convex hull of ``points`` equal to ``{x : G x <= h}`` (polygon, segment or point)."""
    hull = _poly(points)
    if hull.geom_type == "Polygon":
        ring = shapely.get_coordinates(shapely.orient_polygons(hull).exterior)[:-1]  # counter-clockwise
        e = np.roll(ring, -1, axis=0) - ring
        g = np.c_[e[:, 1], -e[:, 0]]  # outward normals
        return g, np.einsum("ij,ij->i", g, ring)
    pts = shapely.get_coordinates(hull)
    a, b = pts[0], pts[-1]
    rows = [np.array([1.0, 0.0]), np.array([-1.0, 0.0]), np.array([0.0, 1.0]), np.array([0.0, -1.0])]
    if hull.geom_type == "LineString":
        e = b - a
        nrm = np.array([e[1], -e[0]])
        rows = [nrm, -nrm, -e, e]
        return np.array(rows), np.array([nrm @ a, -(nrm @ a), -(e @ a), e @ b])
    return np.array(rows), np.array([a[0], -a[0], a[1], -a[1]])


def _vertices(g: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Vertices of the bounded polytope ``{x in R^4 : g x <= h}``: every feasible point where 4 constraints bind."""
    scale = np.abs(h).max() + 1.0
    idx = np.array(list(itertools.combinations(range(len(g)), 4)), dtype=np.intp).reshape(-1, 4)
    a = g[idx]  # (combinations, 4, 4): the 4 constraints of each choice, all solved at once
    regular = np.abs(np.linalg.det(a)) >= 1e-12
    x = np.linalg.solve(a[regular], h[idx[regular]][:, :, None])[:, :, 0]
    feasible = np.all(x @ g.T <= h + 1e-12 * scale, axis=1)
    return x[feasible].reshape(-1, 4)


def _equal_speed(si, sj) -> list:
    """See :func:`_equal_speed_pieces`; cached on the two sets (the pieces do not depend on the skews)."""
    return list(_equal_speed_pieces(tuple(map(tuple, si)), tuple(map(tuple, sj))))


@functools.lru_cache(maxsize=256)
def _equal_speed_pieces(si, sj) -> tuple:
    """Where equal-speed jumps from a point of ``si`` to a point of ``sj`` can pass, as convex pieces.

    Both motors start together and turn at one rate, so the pair moves along
    a diagonal until the motor with the shorter move ``m = min(|da|, |db|)``
    arrives, then along the other axis.  Split the pairs ``(p, q)`` by the
    signs of the two moves and by which motor arrives first: on each part,
    a polytope in ``(p, q)``, the turning point ``c = p + m (s_a, s_b)`` is
    affine in ``(p, q)``.  The diagonal legs then lie in the hull of the
    points ``p`` and ``c`` at the polytope's vertices, the axis legs in the
    hull of ``c`` and ``q`` there.
    """
    gi, hi = _halfspaces(si)
    gj, hj = _halfspaces(sj)
    out = []
    for sa in (1.0, -1.0):
        for sb in (1.0, -1.0):
            for a_first in (True, False):
                rows = [np.r_[gi_row, 0.0, 0.0] for gi_row in gi] + [np.r_[0.0, 0.0, gj_row] for gj_row in gj]
                rhs = list(hi) + list(hj)
                rows += [np.array([sa, 0.0, -sa, 0.0]), np.array([0.0, sb, 0.0, -sb])]  # s (q - p) >= 0
                # |da| <= |db| when a arrives first, else |db| <= |da|
                rows.append(np.array([-sa, sb, sa, -sb]) if a_first else np.array([sa, -sb, -sa, sb]))
                rhs += [0.0, 0.0, 0.0]
                v = _vertices(np.array(rows), np.array(rhs))
                if not len(v):
                    continue
                p, q = v[:, :2], v[:, 2:]
                m = sa * (q[:, 0] - p[:, 0]) if a_first else sb * (q[:, 1] - p[:, 1])
                c = p + m[:, None] * np.array([sa, sb])
                tag = f"moves ({'+' if sa > 0 else '-'}, {'+' if sb > 0 else '-'}), {'a' if a_first else 'b'} first"
                out.append((f"{tag}, diagonal leg", _poly(np.vstack([p, c]))))
                out.append((f"{tag}, axis leg", _poly(np.vstack([c, q]))))
    return tuple(out)


def _band_widths(d: DesignReading, start_skew_s: float | None = None,
                 clock_offset_s: float | None = None) -> tuple[float, float]:
    """Half-widths (long, short) of the phase-locked band, rad: ``s sigma + d`` and ``d``.

    A motor that starts up to ``sigma`` later has moved up to ``s sigma`` less
    than on the equal-speed path; a boat whose cycle ends up to ``delta``
    later is within ``A_max (1 - cos(2 pi delta / T_min))`` of its boundary
    angle while the other moves.  ``sigma`` and ``delta`` default to the
    design's declared skews.  Both widths grow with each skew (for
    ``2 pi delta / T_min <= pi / 2``, which is required).
    """
    rate, sigma, delta, t_min = d.skews
    sigma = sigma if start_skew_s is None else float(start_skew_s)
    delta = delta if clock_offset_s is None else float(clock_offset_s)
    if not (math.isfinite(sigma) and sigma >= 0 and math.isfinite(delta) and delta >= 0):
        raise ProofError(f"skews start_skew_s={sigma!r}, clock_offset_s={delta!r} must be finite times >= 0 s")
    wd = 2.0 * _PI / t_min * delta
    if wd > _PI / 2:
        raise ProofError(f"clock_offset_s={delta!r} is more than a quarter of the shortest period {t_min!r} s")
    dd = d.a_max * (1.0 - math.cos(wd))
    return rate * sigma + dd, dd


def phase_deviation(d: DesignReading, clock_offset_s: float | None = None) -> float:
    """``e = w_max delta`` (at most 2): the largest ``|cos(w t) - cos(w (t - delta))|`` over the admissible periods.

    ``w_max = 2 pi / T_min``; ``delta`` defaults to the design's declared clock offset.
    """
    delta = d.skews[2] if clock_offset_s is None else float(clock_offset_s)
    return min(2.0, 2.0 * _PI / d.skews[3] * delta)


def _band(leg, wa: float, wb: float, box):
    """A leg's hull swept by the box ``[-wa, wa] x [-wb, wb]`` (widths grown by 1e-12 rad), cut to ``box``."""
    pts = shapely.get_coordinates(leg)
    wa, wb = wa + 1e-12, wb + 1e-12
    swept = _poly([(x + i * wa, y + j * wb) for x, y in pts for i in (-1.0, 1.0) for j in (-1.0, 1.0)])
    return swept.intersection(shapely.box(*box))


def jump_cases(d: DesignReading) -> list[tuple[str, float]]:
    """The ``(pair kind, amplitude ratio)`` cases of X: the horizontal pair, and a column at every ratio in use."""
    return [("horizontal", 1.0)] + [("vertical", r) for r in d.ratios()]


def _jumps(d: DesignReading, transition: str, reverse: bool = False, *, skews: tuple | None = None,
           cases: list | None = None):
    """X's regions: every two cycle-boundary sets joined as the motor model allows (None: a model unknown here).

    ``skews``: ``(start_skew_s, clock_offset_s)`` of the phase-locked bands
    (default the design's declared ones); ``cases``: the ``(kind, ratio)``
    cases (default :func:`jump_cases`).
    """
    if transition not in ("synchronized", "independent", "equal-speed", "phase-locked"):
        return None
    if transition == "phase-locked" and d.skews is None:
        return None
    out = []
    for kind, ratio in (jump_cases(d) if cases is None else cases):
        sets = _boundary_sets(d, kind, ratio, reverse)
        if transition == "phase-locked":  # equal-speed legs widened into bands (docs/model.md)
            long_w, short_w = _band_widths(d, *(skews or (None, None)))
            for li, si in sets:
                for lj, sj in sets:
                    both = np.array(list(si) + list(sj), dtype=float)
                    box = (*both.min(axis=0), *both.max(axis=0))
                    lab = f"{kind}{'' if kind == 'horizontal' else f' ratio {ratio:.6g}'}: {li} -> {lj}"
                    for piece, g in _equal_speed(si, sj):
                        wa, wb = (short_w, long_w) if "a first" in piece else (long_w, short_w)
                        out.append((kind, f"{lab}, {piece} band", _band(g, wa, wb, box)))
            continue
        if transition == "equal-speed":  # the path depends on the direction: every ordered choice
            for li, si in sets:
                for lj, sj in sets:
                    lab = f"{kind}{'' if kind == 'horizontal' else f' ratio {ratio:.6g}'}: {li} -> {lj}"
                    out += [(kind, f"{lab}, {piece}", g) for piece, g in _equal_speed(si, sj)]
            continue
        for i in range(len(sets)):
            for j in range(i, len(sets)):
                pts = np.array(list(sets[i][1]) + list(sets[j][1]), dtype=float)
                if transition == "independent":
                    lo, hi = pts.min(axis=0), pts.max(axis=0)
                    pts = np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
                lab = f"{kind}{'' if kind == 'horizontal' else f' ratio {ratio:.6g}'}: {sets[i][0]} -> {sets[j][0]}"
                out.append((kind, lab, _poly(pts)))
    return out


#: claim B's bracket cases: (name in the certificate, region builder for ratio g)
def b_regions(d: DesignReading, case: str, g: float) -> list:
    """Claim B's regions for one bracket case at ratio ``g``: capped fans, or the uncapped wedges."""
    if case == "capped":
        return [(k, f"capped fan, {lab}", geom) for k, lab, geom in _columns(d, g, reverse=False)]
    centre, low = ((0.0, 0.0), 0.0) if case == "uncapped" else ((_PI, _PI), 1.0)
    return [("vertical", f"{case.replace('_', ' ')} wedge, slopes {low:g} to {g:.6g}, half {h:+d}",
             _wedge(g, centre, h, low)) for h in (1, -1)]


B_CASES = ("capped", "uncapped", "uncapped_reverse")
_RATIO_MAX = 1e6  # the largest amplitude ratio a bracket may state (the search stops at 64)


def b_brackets(cert: dict) -> dict:
    """Claim B's brackets as the certificate states them: per case ``bracket``, ``witness_rad``, ``witness_status``."""
    ob = next((o for o in cert.get("obligations", []) if isinstance(o, dict) and o.get("id") == "B"), None)
    det = ob.get("details") if isinstance(ob, dict) else None
    out = {}
    if not isinstance(det, dict):
        return out
    for case in B_CASES:
        c = det.get(case)
        if not isinstance(c, dict):
            continue
        br = c.get("bracket")
        if not (isinstance(br, list) and len(br) == 2):
            raise ProofError(f"certificate B details.{case}.bracket={br!r} must be [safe end, contact end]")
        low = 0.0 if case == "uncapped" else 1.0
        for v in br:
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                                  or not low <= v <= _RATIO_MAX):
                raise ProofError(f"certificate B details.{case}.bracket={br!r} must hold ratios in [{low:g}, "
                                 f"{_RATIO_MAX:g}] or null")
        w = c.get("witness_rad")
        if w is not None and not (isinstance(w, list) and len(w) == 2 and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in w)):
            raise ProofError(f"certificate B details.{case}.witness_rad={w!r} must be two finite angles")
        out[case] = {"bracket": br, "witness_rad": w, "witness_status": c.get("witness_status"),
                     "touches_at_start": bool(c.get("touches_at_start"))}
    return out


def required_regions(d: DesignReading, transition: str, margin: float, brackets: dict | None = None) -> dict:
    """Per obligation, the ``(pair, label, geometry)`` the leaves must cover, built from the model.

    - H: a horizontal pair, any centrelines ``phi0_a, phi0_b in {0, pi}``, any
      amplitudes in ``[0, A_max]``, the whole cycle ``c = cos(wt) in [-1, 1]``:
      ``(phi0_a + cos(phi0_a) A_a c, phi0_b + cos(phi0_b) A_b c)``, i.e. for each
      centreline pair and each sign of ``c`` the square of side ``A_max``.
    - V: a column pair shares ``phi0``; the rear amplitude is between 1 and
      ``r`` times the front one, for every ratio ``r`` in use; the union over
      the cycle is the fan triangle, per sign of ``c``.
    - X: at a cycle boundary a pair stands in one of its boundary sets;
      a ``synchronized`` jump sweeps a segment between two of them, hence the
      convex hull of each two (one included); ``independent`` sweeps the
      spanned rectangle, hence the bounding box; ``equal-speed`` a diagonal
      then an axis-parallel leg (:func:`_equal_speed`).
    - D: settled by ``2 sqrt(2) r_t - 2 r_max > margin`` when that holds
      (each outline lies in its disc), else the torus for both diagonal kinds;
      and the torus of every farther kind whose disc bound does not settle
      it (:meth:`DesignReading.far_kinds`: long tails reach past the
      neighbours).
    - B (from the certificate's ``brackets``, :func:`b_brackets`): at the
      safe end ``g`` of each bracket, the capped fans to ratio ``g`` about
      both centrelines, or the paper's uncapped lines through ``(0, 0)``
      with slopes in ``[0, g]`` (through ``(pi, pi)``: ``[1, g]``) inside
      the square of side pi, both halves.
    - R: V's fans and X's synchronized jump regions with the wake order of
      travel: a reverse column's front boat has the larger amplitude.

    ``out["X"]`` is None for a motor model the checker does not know.
    """
    A = d.a_max
    out = {"H": [], "V": [], "B": [], "X": [], "D": [], "R": []}
    for case, b in (brackets or {}).items():
        if b["bracket"][0] is not None:
            out["B"] += b_regions(d, case, float(b["bracket"][0]))
    for r in d.ratios():
        out["R"] += [(k, f"travel order: {lab}", g) for k, lab, g in _columns(d, r, reverse=True)]
    out["R"] += [(k, f"travel order, synchronized jump {lab}", g) for k, lab, g in _jumps(d, "synchronized", True)]
    for pa in (0.0, _PI):
        for pb in (0.0, _PI):
            sa, sb = math.cos(pa), math.cos(pb)
            for c in (1.0, -1.0):
                pts = [(pa, pb), (pa + sa * A * c, pb), (pa + sa * A * c, pb + sb * A * c), (pa, pb + sb * A * c)]
                out["H"].append(("horizontal", f"phi0=({_nm(pa)}, {_nm(pb)}), c={'+' if c > 0 else '-'}", _poly(pts)))
    for r in d.ratios():
        out["V"] += _columns(d, r, reverse=False)
    out["X"] = _jumps(d, transition)  # None: a motor model the checker has no regions for
    bound = 2.0 * math.sqrt(2.0) * d.r_t - 2.0 * d.r_max
    open_kinds = ([] if bound > margin else ["diagonal-right", "diagonal-left"]) + list(d.far_kinds(margin))
    sq = _poly([(-_PI, -_PI), (_PI, -_PI), (_PI, _PI), (-_PI, _PI)])
    out["D"] = [(k, "all angles [-pi, pi]^2", sq) for k in open_kinds]
    return out
