"""Admissible sets for general waveforms: where a controller may put the centrelines of a neighbour pair.

For one pair kind and an amplitude bound ``A``, the centreline plane
``(phi0_a, phi0_b) in [-pi, pi)^2`` is cut into ``n x n`` cells; each cell is
classed by what is *proven for every centreline pair in it*, with the shared
rigorous checker (:func:`~modboat_verify.kernel.checker.region_min`) on
regions that contain every motion of the class:

``every-phase``
    Any amplitudes up to ``A`` each and any phase offsets (and so any clock
    offset): the pair visits ``(phi0_a + a cos x, phi0_b + b cos y)`` for
    arbitrary ``x, y``, so the cell grown by ``A`` in both angles.
``zero-phase``
    Any amplitudes up to ``A`` each, the boats in step (equal phases): the
    pair visits ``(phi0_a + a c, phi0_b + b c)``, ``c in [-1, 1]``, whose union
    over the amplitudes is the two quadrant boxes of same-sign deviations:
    the cell grown by ``[0, A]`` in both angles and by ``[-A, 0]`` in both.
``rest-only``
    The cell itself (every amplitude 0) is safe, the in-step motion not proven.
``contact-at-rest``
    Some centreline pair of the cell touches at rest (a kernel witness): no
    command with those centrelines has a stop.
``undecided``
    Neither within the budget (treat as unsafe).

The classes are nested (every-phase implies zero-phase implies rest-only), and
the table records, per cell, the certified lower bound of the clearance over
the region of its class (m).  The table is a JSON file a controller can load
(:meth:`AdmissibleTable.from_json`); :func:`admissible_figure` draws it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers

import numpy as np

from ..kernel.checker import PairChecker, SAFE, UNSAFE
from ..kernel.clearance import _check_design, _check_margin

__all__ = ["ADMISSIBLE_CLASSES", "AdmissibleTable", "admissible_sets", "admissible_figure"]

#: the classes, in order of what they allow (their codes are the positions)
ADMISSIBLE_CLASSES = ("every-phase", "zero-phase", "rest-only", "contact-at-rest", "undecided")
_FORMAT = "modboat-verify.admissible/1"


@dataclasses.dataclass(frozen=True, eq=False)
class AdmissibleTable:
    """The admissible-set table of one pair kind (see the module docstring).

    Attributes
    ----------
    kind : str
    amplitude_rad : float, rad
        The amplitude bound ``A`` of every motion covered.
    margin_m : float, m
    edges : ndarray (n + 1,), rad
        Cell edges of both centreline axes, ``-pi`` to ``pi``.
    classes : ndarray (n, n) of int
        ``classes[i, j]``: the class code (:data:`ADMISSIBLE_CLASSES`) of the
        cell ``[edges[i], edges[i+1]] x [edges[j], edges[j+1]]`` of ``(phi0_a, phi0_b)``.
    lower_bound_m : ndarray (n, n), m
        Certified least clearance over the region of the cell's class (NaN for
        the last two classes).
    """

    kind: str
    amplitude_rad: float
    margin_m: float
    edges: np.ndarray
    classes: np.ndarray
    lower_bound_m: np.ndarray

    def lookup(self, phi0_a: float, phi0_b: float) -> str:
        """The class of the cell holding ``(phi0_a, phi0_b)`` (rad, wrapped to ``[-pi, pi)``); a point on
        a cell edge gets the worse of the cells that share it."""
        n = len(self.edges) - 1
        cells = []
        for v in (phi0_a, phi0_b):
            w = (float(v) + math.pi) % (2 * math.pi) - math.pi
            cells.append({min(n - 1, max(0, int(np.searchsorted(self.edges, w, side=s)) - 1))
                          for s in ("left", "right")})
        worst = max(int(self.classes[i, j]) for i in cells[0] for j in cells[1])
        return ADMISSIBLE_CLASSES[worst]

    def counts(self) -> dict:
        """Cells per class."""
        return {c: int(np.sum(self.classes == k)) for k, c in enumerate(ADMISSIBLE_CLASSES)}

    def to_dict(self) -> dict:
        lb = [[None if not math.isfinite(v) else float(v) for v in row] for row in self.lower_bound_m.tolist()]
        return {"format": _FORMAT, "kind": self.kind, "amplitude_rad": self.amplitude_rad, "margin_m": self.margin_m,
                "classes_legend": list(ADMISSIBLE_CLASSES), "edges_rad": self.edges.tolist(),
                "classes": self.classes.tolist(), "lower_bound_m": lb}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> "AdmissibleTable":
        """Load a table written by :meth:`to_json` (ValueError when it is not one)."""
        try:
            d = json.loads(text)
            if d.get("format") != _FORMAT:
                raise ValueError(f"format {d.get('format')!r} is not {_FORMAT!r}")
            edges = np.asarray(d["edges_rad"], dtype=float)
            classes = np.asarray(d["classes"], dtype=np.int64)
            lb = np.asarray([[math.nan if v is None else v for v in row] for row in d["lower_bound_m"]], dtype=float)
            n = len(edges) - 1
            if classes.shape != (n, n) or lb.shape != (n, n) or classes.min() < 0 or classes.max() >= len(
                    ADMISSIBLE_CLASSES):
                raise ValueError("shapes or class codes do not match the edges")
            return cls(str(d["kind"]), float(d["amplitude_rad"]), float(d["margin_m"]), edges, classes, lb)
        except (KeyError, TypeError, json.JSONDecodeError, AttributeError) as exc:
            raise ValueError(f"not an admissible-set table: {exc!r}") from None


def admissible_sets(design=None, kind: str = "vertical", amplitude: float | None = None, *, n: int = 32,
                    margin: float = 0.0, max_evaluations: int = 20_000) -> AdmissibleTable:
    """Class every cell of the centreline plane of one pair kind (see the module docstring).

    Parameters
    ----------
    design : TailDesign or None
    kind : str
        A pair kind of the checker (``vertical``, ``horizontal``, the diagonals).
    amplitude : float or None, rad
        The amplitude bound ``A``; default the design's ``A_max``.
    n : int
        Cells per axis (2 to 512).
    margin : float, m
    max_evaluations : int
        Kernel budget per region.

    Returns
    -------
    AdmissibleTable

    Examples
    --------
    >>> t = admissible_sets(None, "vertical", 1.0, n=16)
    >>> t.classes.shape, t.lookup(0.1, 0.1)
    ((16, 16), 'every-phase')

    A cell is classed by its worst point, so a coarse table is conservative:
    at ``n=4`` the cell that holds ``(0.1, 0.1)`` spans ``[0, pi/2]^2`` and is
    only ``rest-only``.
    """
    design = _check_design(design)
    margin = _check_margin(margin)
    a = design.amplitude_max if amplitude is None else amplitude
    if isinstance(a, bool) or not isinstance(a, numbers.Real) or not (0 <= a <= 8) or math.isnan(a):
        raise ValueError(f"amplitude={amplitude!r} must be a number in [0, 8] rad")
    a = float(a)
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or not 2 <= n <= 512:
        raise ValueError(f"n={n!r} must be an integer in [2, 512]")
    pc = PairChecker(design, margin=margin)
    if kind not in pc.codes:
        raise ValueError(f"kind={kind!r} is unknown; use one of {list(pc.codes)}")
    edges = -math.pi + 2.0 * math.pi * np.arange(n + 1) / n
    edges[-1] = math.pi
    lo, hi = edges[:-1], edges[1:]
    ia, ib = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    ia, ib = ia.ravel(), ib.ravel()

    def boxes(xa0, xa1, xb0, xb1):
        return np.stack([np.stack([xa0, xb0], 1), np.stack([xa1, xb0], 1), np.stack([xa1, xb1], 1),
                         np.stack([xa0, xb1], 1)], axis=1)

    def run(regs):
        return pc.check([kind] * len(regs), regs, max_evaluations=max_evaluations)

    rest = run(boxes(lo[ia], hi[ia], lo[ib], hi[ib]))
    every = run(boxes(lo[ia] - a, hi[ia] + a, lo[ib] - a, hi[ib] + a))
    q1 = run(boxes(lo[ia], hi[ia] + a, lo[ib], hi[ib] + a))
    q3 = run(boxes(lo[ia] - a, hi[ia], lo[ib] - a, hi[ib]))
    cls = np.full(n * n, 4, dtype=np.int64)
    lb = np.full(n * n, math.nan)
    r_safe = rest.status == SAFE
    z_safe = r_safe & (q1.status == SAFE) & (q3.status == SAFE)
    e_safe = z_safe & (every.status == SAFE)
    cls[rest.status == UNSAFE] = 3
    cls[r_safe] = 2
    lb[r_safe] = rest.lower_bound[r_safe]
    cls[z_safe] = 1
    lb[z_safe] = np.minimum(q1.lower_bound, q3.lower_bound)[z_safe]
    cls[e_safe] = 0
    lb[e_safe] = every.lower_bound[e_safe]
    return AdmissibleTable(kind, a, margin, edges, cls.reshape(n, n), lb.reshape(n, n))


def admissible_figure(tables, path) -> None:
    """Draw tables side by side (classes over the centreline plane, degrees) into an image file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    tables = list(tables)
    cmap = ListedColormap(["#1a9850", "#91cf60", "#fee08b", "#d73027", "#999999"])
    fig, axes = plt.subplots(1, len(tables), figsize=(4.2 * len(tables), 4.2), squeeze=False)
    for ax, t in zip(axes[0], tables):
        deg = np.degrees(t.edges)
        ax.pcolormesh(deg, deg, t.classes.T, cmap=cmap, vmin=-0.5, vmax=4.5)
        ax.set_title(f"{t.kind}, A <= {t.amplitude_rad:g} rad, margin {t.margin_m * 1e3:g} mm")
        ax.set_xlabel("phi0 of the first boat (deg)")
        ax.set_ylabel("phi0 of the second boat (deg)")
        ax.set_aspect("equal")
    handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(k)) for k in range(len(ADMISSIBLE_CLASSES))]
    fig.legend(handles, ADMISSIBLE_CLASSES, loc="lower center", ncol=len(ADMISSIBLE_CLASSES))
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
