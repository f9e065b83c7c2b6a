"""What every collision-space figure shares: the axis window, the admissible operating set, labels, file formats.

The ``map`` command and the certificate's report draw the clearance of a
pair over its motor-angle plane ``(phi_a, phi_b)``.  Both use

- the same window, ``[-pi, 2 pi)`` on each axis (one and a half periods), so
  that both centrelines (0 and pi) and the sets around them lie inside and a
  figure of one command can be laid over one of the other;
- the admissible operating set of the pair: every angle pair the paper's
  controller can command (:func:`admissible_regions`), outlined and named
  in the legend;
- witness markers whose labels never overlap (:func:`label_points`);
- a title that carries the units and, for a pair that cannot touch, says why
  the map has no contact (:func:`empty_reason`);
- :func:`save_figure`, which writes PNG, SVG or PDF at a chosen resolution.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .regions import column_regions, horizontal_regions

__all__ = [
    "WINDOW_RAD",
    "FIGURE_FORMATS",
    "tile",
    "largest_column_ratio",
    "admissible_regions",
    "draw_admissible",
    "label_points",
    "empty_reason",
    "save_figure",
]

_PI = math.pi

#: The displayed range of both motor angles, rad: one and a half periods from -pi.
WINDOW_RAD = (-_PI, 2.0 * _PI)

#: File formats :func:`save_figure` writes.
FIGURE_FORMATS = ("png", "svg", "pdf")


def tile(values: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Repeat a periodic ``(n, n)`` grid over :data:`WINDOW_RAD`.

    Parameters
    ----------
    values : ndarray (n, n)
        ``values[i, j]`` at ``(phi[i], phi[j])``.
    phi : ndarray (n,), rad
        Evenly spaced, ascending, one period long.

    Returns
    -------
    (angles, tiled) : ndarray (m,), ndarray (m, m)
        The grid angles inside the window and the values there.
    """
    phi = np.asarray(phi, dtype=float)
    ext = np.concatenate([phi - 2 * _PI, phi, phi + 2 * _PI])
    keep = (ext >= WINDOW_RAD[0] - 1e-12) & (ext < WINDOW_RAD[1] - 1e-12)
    idx = np.concatenate([np.arange(len(phi))] * 3)[keep]
    return ext[keep], values[np.ix_(idx, idx)]


def largest_column_ratio(design) -> float:
    """The largest amplitude ratio of a column pair the design's controller commands (>= 1).

    The larger of the ``gamma`` table and of ``alpha(k-1)/alpha(k)`` (the
    paper's wake rule), since the two may disagree (claim K).
    """
    ratios = [1.0, *(float(g) for g in design.gamma)]
    a = [float(x) for x in design.alpha]
    ratios += [a[k - 1] / a[k] for k in range(1, len(a)) if a[k] > 0]
    return max(ratios)


def admissible_regions(design, kind: str, ratio: float | None = None) -> list[dict]:
    """The pair's admissible operating set as convex polygons in ``(phi_a, phi_b)``, rad.

    ``horizontal`` and diagonal pairs: two boats in different columns, each on
    either centreline at any amplitude in ``[0, A_max]`` (the H squares).
    ``vertical``: a column pair shares its centreline and its amplitudes are in
    a ratio between 1 and ``ratio`` (the V fans; default
    :func:`largest_column_ratio`).

    Returns
    -------
    list of dict
        As :func:`~modboat_verify.proof.regions.horizontal_regions` /
        :func:`~modboat_verify.proof.regions.column_regions` return them.
    """
    if kind == "vertical":
        r = largest_column_ratio(design) if ratio is None else float(ratio)
        return [*column_regions(design, r, phi0=0.0), *column_regions(design, r, phi0=_PI)]
    return horizontal_regions(design)


def draw_admissible(ax, design, kind: str, *, scale: float = 1.0, ratio: float | None = None,
                    colour: str = "#1f77b4") -> None:
    """Outline the admissible operating set on ``ax`` (angles times ``scale``), with one legend entry."""
    regions = admissible_regions(design, kind, ratio)
    if kind == "vertical":
        r = largest_column_ratio(design) if ratio is None else float(ratio)
        label = f"admissible: column pair, one centreline, amplitude ratio 1..{r:.3g} (V)"
    else:
        claim = "D" if kind.startswith("diagonal") else "H"  # the claim that covers this pair's set
        label = f"admissible: each boat on 0 or pi, amplitude 0..{design.amplitude_max:g} rad ({claim})"
    for i, reg in enumerate(regions):
        v = np.vstack([reg["vertices"], reg["vertices"][:1]]) * scale
        ax.plot(v[:, 0], v[:, 1], color=colour, lw=1.0, label=label if i == 0 else None)


def label_points(ax, points, *, scale: float = 1.0, min_sep: float = 0.15, marker: str = "x") -> None:
    """Mark witness points and label them so that no two labels overlap.

    Parameters
    ----------
    points : iterable of (str, float, float)
        ``(label, phi_a, phi_b)`` in rad.
    min_sep : float, rad
        Points closer than this share one marker and one label (``"H, X"``);
        labels of nearby groups are pushed to alternating sides.
    """
    groups: list[list] = []
    for name, a, b in points:
        for g in groups:
            if abs(g[1] - a) < min_sep and abs(g[2] - b) < min_sep:
                if name not in g[0]:
                    g[0].append(name)
                break
        else:
            groups.append([[name], a, b])
    offsets = ((6, 6), (6, -12), (-18, 6), (-18, -12))
    placed: list[tuple[float, float]] = []
    for i, (names, a, b) in enumerate(groups):
        near = sum(1 for pa, pb in placed if abs(pa - a) < 4 * min_sep and abs(pb - b) < 4 * min_sep)
        dx, dy = offsets[near % len(offsets)]
        ax.plot([scale * a], [scale * b], marker, color="k", ms=8,
                label="witness: least clearance of a claim" if i == 0 else None)
        ax.annotate(", ".join(names), (scale * a, scale * b), textcoords="offset points", xytext=(dx, dy),
                    fontsize=8, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})
        placed.append((a, b))


def empty_reason(design, kind: str, least_clearance_m: float, margin_m: float) -> str:
    """Why a pair's map shows no contact, for its title ('' when it does show some)."""
    if least_clearance_m <= margin_m:
        return ""
    if kind.startswith("diagonal"):
        bound = 2.0 * math.sqrt(2.0) * design.r_t - 2.0 * design.r_max
        if bound > margin_m:
            return f"no contact anywhere: clearance >= 2 sqrt(2) r_t - 2 r_max = {1e3 * bound:.1f} mm (claim D)"
    return f"no contact at any angle: least clearance {1e3 * least_clearance_m:.1f} mm"


def save_figure(fig, path, *, fmt: str | None = None, dpi: int = 150) -> Path:
    """Save ``fig`` as PNG, SVG or PDF (from ``fmt``, else the suffix of ``path``); returns the path written.

    Raises
    ------
    ValueError
        A format other than png, svg or pdf, or a dpi outside [20, 1200].
    """
    p = Path(path)
    fmt = (fmt or p.suffix.lstrip(".") or "png").lower()
    if fmt not in FIGURE_FORMATS:
        raise ValueError(f"figure format {fmt!r} is not one of {', '.join(FIGURE_FORMATS)}")
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 20 <= dpi <= 1200:
        raise ValueError(f"dpi={dpi!r} must be an integer in [20, 1200] dots per inch")
    if p.suffix.lstrip(".").lower() != fmt:
        p = p.with_suffix(f".{fmt}")
    fig.savefig(p, format=fmt, dpi=dpi)
    return p
