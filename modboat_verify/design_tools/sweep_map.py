"""Pictures of a design-space sweep: the 2-D map (verdict, least margin, safe boundary) and the 1-D profile."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .sweep import _motors_of

__all__ = ["sweep_figure", "FIGURE_FORMATS"]

FIGURE_FORMATS = ("png", "svg", "pdf")


def _edges(v: tuple) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def sweep_figure(result, path, *, formats=("png",), dpi: int = 120) -> list[Path]:
    """Draw a sweep and write it as ``path`` with each suffix of ``formats``.

    A 2-D sweep is a map over the two parameters: the least margin left
    (certified lower bound of the clearance minus the margin, mm) as a colour
    scale with its colour bar, grey for parameter values that make no
    admissible design, a mark per point (``o`` safe, ``x`` unsafe, ``+``
    undecided within the evaluation budget), and the
    safe region's boundary as a black contour.  A 1-D sweep plots the least
    margin against the parameter, with the bisected boundaries.

    Parameters
    ----------
    result : SweepResult
    path : path
        File name without suffix (``DIR/map``).
    formats : sequence of {"png", "svg", "pdf"}
    dpi : int
        Resolution of a PNG, dots per inch.

    Returns
    -------
    list of Path
    """
    bad = [f for f in formats if f not in FIGURE_FORMATS]
    if bad or not formats:
        raise ValueError(f"formats={list(formats)!r}: choose from {list(FIGURE_FORMATS)}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    axes = result.axes
    pts = result.points
    margin_mm = np.array([np.nan if p["least_margin_m"] is None else p["least_margin_m"] * 1000.0 for p in pts])
    verdict = [p["verdict"] for p in pts]
    title = (f"{result.spec['design_name']}: obligations {' '.join(result.spec['obligations'])}, margin "
             f"{result.spec['margin_m'] * 1000:g} mm,\nmotors {_motors_of(result.spec)}")
    fig, ax = plt.subplots(figsize=(7.2, 6.0) if len(axes) == 2 else (7.2, 4.6), dpi=dpi)
    if len(axes) == 2:
        ny, nx = axes[0].n, axes[1].n  # first axis on y, second on x
        z = margin_mm.reshape(ny, nx)
        xs, ys = np.asarray(axes[1].values), np.asarray(axes[0].values)
        finite = z[np.isfinite(z)]
        lo = float(finite.min()) if finite.size else -1.0
        hi = float(finite.max()) if finite.size else 1.0
        lo, hi = min(lo, -1e-3), max(hi, 1e-3)
        ax.set_facecolor("#bbbbbb")
        mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(z), cmap="RdBu",
                             norm=TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi), shading="flat")
        cb = fig.colorbar(mesh, ax=ax)
        cb.set_label("least margin left, mm (certified lower bound)")
        safe = np.array([v == "safe" for v in verdict], dtype=float).reshape(ny, nx)
        if 0.0 < safe.sum() < safe.size and nx > 1 and ny > 1:
            ax.contour(xs, ys, safe, levels=[0.5], colors="k", linewidths=1.6)
        gx, gy = np.meshgrid(xs, ys)
        vs = np.array(verdict).reshape(ny, nx)
        for v, mk in (("safe", "o"), ("unsafe", "x"), ("undecided", "+")):
            sel = vs == v
            if sel.any():
                label = "undecided (evaluation budget)" if v == "undecided" else v
                if mk == "o":
                    ax.scatter(gx[sel], gy[sel], marker=mk, s=14, facecolors="none", edgecolors="k",
                               linewidths=0.8, label=label)
                else:
                    ax.scatter(gx[sel], gy[sel], marker=mk, s=22 if v == "undecided" else 14, c="k",
                               linewidths=0.8, label=label)
        if (vs == "invalid").any():
            ax.scatter([], [], marker="s", c="#bbbbbb", label="no admissible design")
        ax.plot([], [], "k-", label="safe-region boundary")
        # below the axes, never over a grid point
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=5, fontsize=7, frameon=False)
        ax.set_xlabel(axes[1].parameter.label)
        ax.set_ylabel(axes[0].parameter.label)
    else:
        xs = np.asarray(axes[0].values)
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.plot(xs, margin_mm, "-", color="0.3", lw=1)
        for v, mk, col in (("safe", "o", "tab:blue"), ("unsafe", "x", "tab:red"), ("undecided", "+", "0.3")):
            sel = np.array([q == v for q in verdict])
            if sel.any():
                ax.scatter(xs[sel], np.where(np.isnan(margin_mm[sel]), 0.0, margin_mm[sel]), marker=mk, c=col,
                           label="undecided (evaluation budget)" if v == "undecided" else v, zorder=3)
        inval = np.array([q == "invalid" for q in verdict])
        if inval.any():
            for x in xs[inval]:
                ax.axvspan(x - 0.5 * (xs[1] - xs[0] if len(xs) > 1 else 1), x + 0.5 * (xs[1] - xs[0] if len(xs) > 1 else 1),
                           color="#dddddd", lw=0)
            ax.axvspan(0, 0, color="#dddddd", label="no admissible design")
        for b in result.boundaries:
            ax.axvline(b["safe_value"], color="k", ls="--", lw=1)
            ax.annotate(f"{b['safe_value']:.6g} {b['unit']}", (b["safe_value"], 0), rotation=90, fontsize=7,
                        xytext=(3, 6), textcoords="offset points")
        ax.set_xlabel(axes[0].parameter.label)
        ax.set_ylabel("least margin left, mm")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=5, fontsize=7, frameon=False)
    ax.set_title(title, fontsize=8)
    fig.tight_layout()
    out = []
    base = Path(path)
    base.parent.mkdir(parents=True, exist_ok=True)
    for f in formats:
        p = base.with_suffix(f".{f}")
        fig.savefig(p, dpi=dpi)
        out.append(p)
    plt.close(fig)
    return out
