"""Markdown report and collision-space figures for a :class:`~modboat_verify.proof.certification.Certificate`.

``write_report(cert, out_dir)`` writes ``certificate.json``, ``report.md`` and
one PNG per pair kind: the clearance of the pair over motor-angle space (the
paper's collision-space figure, App. B) from the checker's clearance field,
with the contact set, the margin band, the admissible motions the
obligations checked (H squares, V fans), the ``gamma_max`` lines, and the
witnesses.  The Markdown text carries no timings, so it is reproducible.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..kernel.checker import clearance_field
from .regions import column_regions, horizontal_regions

__all__ = ['write_report', 'markdown_report', 'collision_figure']

_PI = math.pi
_KINDS = ("vertical", "horizontal", "diagonal-right", "diagonal-left")


def _mm(v) -> str:
    if v is None or isinstance(v, str):
        return "n/a" if v is None else v
    return f"{v * 1000:.3f} mm"


def markdown_report(cert, figures: dict | None = None) -> str:
    """The certificate as Markdown (no timings).

    Parameters
    ----------
    cert : Certificate
    figures : dict, optional
        Pair kind -> relative path of its PNG, linked from the report.

    Examples
    --------
    >>> from modboat_verify.proof.certification import certify          # doctest: +SKIP
    >>> markdown_report(certify()).splitlines()[0]           # doctest: +SKIP
    '# Certificate: modboat'
    """
    d = cert.design
    g = cert.gamma_max
    out = [
        f"# Certificate: {d.name}",
        "",
        f"- verdict: **{cert.verdict}** (every safety obligation H, V, A, B, D, X holds and the sampled sweep found "
        "no contact under the declared motor model)" if cert.safe else f"- verdict: **{cert.verdict}**",
        f"- design sha256 `{d.content_hash()}`",
        f"- margin {cert.margin_m * 1000:g} mm; motors at cycle changes: `{cert.transition}`",
        f"- rigour: Lipschitz constant r_max = {d.r_max * 1000:.1f} mm/rad per angle, kernel error bound "
        f"{cert.rigour['kernel_error_m'] * 1e6:.3f} um, region tolerance {cert.rigour['region_tol_m'] * 1e6:g} um. "
        "Region checks are proofs over the continuum; the configuration sweep and claim A are sampled.",
        f"- gamma_max: uncapped (paper's construction) {_g(g['uncapped'])}, capped at A_max {_g(g['capped'])} "
        f"(bisection bracket width {g['precision']:g}); the paper gives about {g['paper']}.",
        "",
        "## Obligations",
        "",
        "| id | holds | kind | min clearance (certified) | least found | where (phi_a, phi_b) rad | method |",
        "|----|-------|------|---------------------------|-------------|--------------------------|--------|",
    ]
    for o in cert.obligations:
        where = ""
        if o.witness and "phi_a_rad" in o.witness:
            where = f"({o.witness['phi_a_rad']:.4f}, {o.witness['phi_b_rad']:.4f}) {o.witness.get('pair', '')}"
        kind = ("safety" if o.safety else "consistency") + (", proof" if o.proven else ", sampled")
        out.append(
            f"| {o.id} | {'yes' if o.holds else '**no**'} | {kind} | {_mm(o.min_clearance_m)} | "
            f"{_mm(o.least_found_m)} | {where} | {o.method} |"
        )
    out += ["", "Claims:", ""]
    for o in cert.obligations:
        out.append(f"- **{o.id}**: {o.claim}")
    out += ["", "## Findings", ""]
    if not cert.findings:
        out.append("None.")
    for f in cert.findings:
        out.append(f"- **[{f.id}]** {f.message}")
    conf = cert.configurations
    out += [
        "",
        "## Configurations (sampled)",
        "",
        f"{conf['certified']} configurations swept, {conf['commands']} commands, {conf['one_column']} one-column "
        f"configurations skipped (not controllable). Counted by size: {conf['by_size']}. "
        f"{conf['sampled']['statement']}.",
        "",
        "| pair kind | least clearance, cycle | configuration | least clearance, jump (declared) | configuration | "
        "least, jump (other model) | configuration |",
        "|---|---|---|---|---|---|---|",
    ]
    for kind, w in conf["worst"].items():
        if not w:
            continue
        cells = []
        for m in ("cycle", "jump", "jump_other"):
            e = w.get(m)
            val = None if e is None else (e["least_found_m"] if e["least_found_m"] is not None else e["lower_bound_m"])
            cells += [_mm(val), "" if e is None else f"`{e['configuration']}`".replace("\n", "/")]
        out.append(f"| {kind} | " + " | ".join(cells) + " |")
    if conf["named"]:
        out += ["", "| configuration | boats | commands | least vertical (cycle / jump) | least horizontal (cycle / jump) |",
                "|---|---|---|---|---|"]
        for row in conf["named"]:
            if not row["swept"]:
                out.append(f"| {row['name']} | {row['n_boats']} | - | {row['reason']} | |")
                continue
            lc = row["least_clearance_m"]

            def pair(kind):
                e = lc.get(kind)
                return "-" if not e else f"{_mm(e['cycle'])} / {_mm(e['jump'])}"

            out.append(f"| {row['name']} | {row['n_boats']} | {row['commands']} | {pair('vertical')} | "
                       f"{pair('horizontal')} |")
    if figures:
        out += ["", "## Collision space", ""]
        for kind, rel in figures.items():
            out += [f"### {kind}", "", f"![{kind} collision space]({rel})", ""]
    return "\n".join(out).rstrip() + "\n"


def _g(v) -> str:
    return "none (no contact)" if v is None else f"{v:.4f}"


def collision_figure(cert, kind: str, path, *, n: int = 512):
    """Draw one pair kind's clearance over ``[-pi, 2 pi]^2`` with the certificate's overlays; save a PNG.

    Parameters
    ----------
    cert : Certificate
    kind : str
        A pair name.
    path : path-like
    n : int
        Pixels per 2 pi (the field is subsampled to this).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap

    design = cert.design
    margin = cert.margin_m
    field = clearance_field(design, kind)
    step = max(1, field.n // n)
    s = field.samples[::step, ::step]  # rows: phi_a, columns: phi_b, nodes at -pi + k h
    m = s.shape[0]
    h = 2 * _PI / m
    # tile to [-pi, 2 pi): one and a half periods per axis, so centrelines at 0 and pi sit inside
    reps = int(math.ceil(1.5 * m))
    tiled = np.tile(s, (2, 2))[:reps, :reps]
    extent = (-_PI - h / 2, -_PI + (reps - 0.5) * h, -_PI - h / 2, -_PI + (reps - 0.5) * h)
    fig, ax = plt.subplots(figsize=(7.5, 7.0), dpi=110)
    levels = [-1.0, 0.0, max(margin, 1e-12), 0.005 + margin, 1.0]
    cmap = ListedColormap(["#d62728", "#ff9f1c", "#c7e9c0", "#74c476"])
    norm = BoundaryNorm(levels, cmap.N)
    # imshow wants rows = y: transpose so phi_a runs along x and phi_b along y
    ax.imshow(tiled.T, origin="lower", extent=extent, cmap=cmap, norm=norm, interpolation="nearest")
    grid = -_PI + h * np.arange(reps)
    ax.contour(grid, grid, tiled.T, levels=[0.0], colors="k", linewidths=0.8)
    if margin > 0:
        ax.contour(grid, grid, tiled.T, levels=[margin], colors="k", linewidths=0.8, linestyles="--")
    a_max = design.amplitude_max
    regions = []
    if kind == "horizontal":
        regions = [(r["vertices"], "#1f77b4") for r in horizontal_regions(design)]
    elif kind == "vertical":
        ratio = cert.obligation("B").details["largest_ratio_in_use"]
        for p0 in (0.0, _PI):
            regions += [(r["vertices"], "#1f77b4") for r in column_regions(design, ratio, phi0=p0)]
        g = cert.gamma_max
        t = np.linspace(-_PI, _PI, 2)
        for slope, style, label in ((g["uncapped"], "-", "gamma_max uncapped"), (g["paper"], ":", "paper's 1.9")):
            if slope is not None:
                x = np.clip(t, -_PI / slope, _PI / slope)
                ax.plot(x, slope * x, "k" + style, lw=1.2, label=f"{label} = {slope:.3f}")
        if g["capped"] is not None:
            gc = g["capped"]
            for p0, sgn in ((0.0, 1.0), (_PI, -1.0)):
                for half in (1, -1):
                    ax.plot([p0, p0 + sgn * half * a_max / gc], [p0, p0 + sgn * half * a_max], color="#9467bd",
                            lw=1.2, label=f"gamma_max capped = {gc:.3f}" if (p0, half) == (0.0, 1) else None)
    for verts, colour in regions:
        v = np.vstack([verts, verts[:1]])
        ax.plot(v[:, 0], v[:, 1], color=colour, lw=1.0)
    for o in cert.obligations:
        w = o.witness
        if w and w.get("pair") == kind and "phi_a_rad" in w:
            ax.plot([w["phi_a_rad"]], [w["phi_b_rad"]], "x", color="k", ms=8)
            ax.annotate(o.id, (w["phi_a_rad"], w["phi_b_rad"]), textcoords="offset points", xytext=(5, 5))
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel("phi_a (rad)" + (" front boat" if kind == "vertical" else ""))
    ax.set_ylabel("phi_b (rad)" + (" rear boat" if kind == "vertical" else ""))
    band = f"orange: clearance <= margin {margin * 1000:g} mm, " if margin > 0 else ""
    ax.set_title(f"{design.name}, {kind} pair: red contact, {band}pale green within 5 mm above the margin", fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def write_report(cert, out_dir, *, stem: str | None = None) -> list[Path]:
    """Write the certificate JSON, the Markdown report and one PNG per pair kind to ``out_dir``.

    Parameters
    ----------
    cert : Certificate
    out_dir : path-like
        Created if missing.
    stem : str, optional
        File names: ``certificate.json``, ``report.md``, ``collision-<kind>.png``
        by default; with a stem ``<stem>.json``, ``<stem>.md``,
        ``<stem>-collision-<kind>.png`` (how ``proofs/certificates/`` is written).

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out_dir)
    if stem is not None and (not stem or "/" in stem or "\\" in stem):
        raise ValueError(f"stem={stem!r} must be a plain file name")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"out directory {str(out)!r} cannot be created: {exc}") from None
    written = []
    figures = {}
    for kind in _KINDS:
        p = out / (f"{stem}-collision-{kind}.png" if stem else f"collision-{kind}.png")
        collision_figure(cert, kind, p)
        figures[kind] = p.name
        written.append(p)
    md = out / (f"{stem}.md" if stem else "report.md")
    md.write_text(markdown_report(cert, figures), encoding="utf-8")
    js = out / (f"{stem}.json" if stem else "certificate.json")
    js.write_text(json.dumps(cert.to_dict(), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return [js, md, *written]
