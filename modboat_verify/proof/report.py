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
from .figures import draw_admissible, empty_reason, label_points, save_figure, tile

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
        f"no contact under `{cert.transition}` motors)" if cert.safe
        else f"- verdict: **{cert.verdict}** with `{cert.transition}` motors at cycle changes",
        f"- design sha256 `{d.content_hash()}`",
        f"- margin {cert.margin_m * 1000:g} mm; motors at cycle changes: `{d.motor_summary(cert.transition)}` "
        f"({ {'declared': 'declared by the design file', 'assumed': 'assumed: the design declares none', 'given': 'given on the command line'}[cert.motor_model_source] })",
        "- claim X under every motor model: " + "; ".join(
            f"`{m}` {'holds' if r['holds'] else 'FAILS'} (least clearance "
            f"{'n/a' if not isinstance(r['lower_bound_m'], float) else format(r['lower_bound_m'] * 1000, '.3f') + ' mm'})"
            for m, r in cert.x_by_model.items()),
        f"- rigour: Lipschitz constant r_max = {d.r_max * 1000:.1f} mm/rad per angle, kernel error bound "
        f"{cert.rigour['kernel_error_m'] * 1e6:.3f} um, region tolerance {cert.rigour['region_tol_m'] * 1e6:g} um. "
        "Region checks are proofs over the continuum; the configuration sweep and claim A are sampled.",
        f"- gamma_max: uncapped (paper's construction) {_g(g['uncapped'], g.get('uncapped_bracket'))}, capped at A_max "
        f"{_g(g['capped'], g.get('capped_bracket'))} "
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
    if cert.tolerances:
        from .certificate import tolerance_lines
        lines = tolerance_lines(cert.tolerances, bullet="- ")
        out += ["", "## Timing tolerances", "", lines[1].rstrip(":") + ".", "", *lines[2:],
                "", f"{cert.tolerances['statement']}."]
    out += _hint_section(cert)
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


def _hint_section(cert) -> list[str]:
    hints = getattr(cert, "hints", ())
    if not hints:
        return []
    return ["", "## Hints", "",
            "Where an obligation fails or holds with little margin: the nearest change of verdict along each "
            "parameter (others as designed), by bisection with the same checker; both ends are checked.", ""] + \
        [f"- {h['message']}" for h in hints]


def _g(v, bracket=None) -> str:
    from .gamma import gamma_max_text

    return gamma_max_text(v, bracket)


#: the claims whose regions lie in each pair kind's plane (X: where its witness is)
_PAIR_CLAIMS = {"vertical": ("V", "B", "R"), "horizontal": ("H",), "diagonal-right": ("D",), "diagonal-left": ("D",)}


def _pair_claims(cert, kind: str) -> str:
    """``"V holds, B holds, R holds, X FAILS"``: the verdict of each claim this pair's figure shows."""
    out = []
    for o in cert.obligations:
        if o.id in _PAIR_CLAIMS[kind] or (o.id == "X" and (o.witness or {}).get("pair") == kind):
            out.append(f"{o.id} {'holds' if o.holds else 'FAILS' if o.safety else 'fails'}")
    return ", ".join(out)


def _draw_x_jump(ax, cert, kind: str) -> None:
    """Outline the cycle-change region that reaches X's witness (the jump X found unsafe, or its closest)."""
    from matplotlib.path import Path as MplPath

    from .figures import largest_column_ratio
    from .regions import transition_regions

    x = next((o for o in cert.obligations if o.id == "X"), None)
    w = (x.witness or {}) if x is not None else {}
    if w.get("pair") != kind or "phi_a_rad" not in w or not w.get("region"):
        return
    pt = (float(w["phi_a_rad"]), float(w["phi_b_rad"]))
    model = w.get("transition") or cert.transition
    ratios = [1.0]
    if kind == "vertical":
        ratios = sorted({1.0, *(float(g) for g in cert.design.gamma), largest_column_ratio(cert.design)})
    for r in ratios:
        for reg in transition_regions(cert.design, kind=kind, transition=model, ratio=r):
            v = np.asarray(reg["vertices"], dtype=float)
            if reg["label"] != w["region"] or len(v) < 3 or not MplPath(v).contains_point(pt, radius=1e-9):
                continue
            v = np.vstack([v, v[:1]])
            ax.fill(v[:, 0], v[:, 1], facecolor="none", edgecolor="k", hatch="//", lw=1.0, ls="--",
                    label=f"jump reaching the X witness: {reg['label']} ({model} motors)")
            return


def collision_figure(cert, kind: str, path, *, n: int = 512, fmt: str | None = None, dpi: int = 150) -> Path:
    """Draw one pair kind's clearance over ``[-pi, 2 pi)^2`` with the certificate's overlays and save it.

    Parameters
    ----------
    cert : Certificate
    kind : str
        A pair name.
    path : path-like
        Where to write; the suffix follows ``fmt``.
    n : int
        Pixels per 2 pi (the field is subsampled to this).
    fmt : {"png", "svg", "pdf"}, optional
        Default: the suffix of ``path`` (png when it has none).
    dpi : int
        Resolution of a PNG.

    Returns
    -------
    Path
        The file written.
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
    grid, tiled = tile(s, -_PI + h * np.arange(m))
    extent = (grid[0] - h / 2, grid[-1] + h / 2, grid[0] - h / 2, grid[-1] + h / 2)
    fig, ax = plt.subplots(figsize=(8.2, 7.0))
    near_mm = 5.0
    m_mm = 1e3 * margin
    # one band per colour that a pixel can take: with no margin there is no "inside the margin" band (it would
    # be empty yet take its share of the colour bar)
    bands = [(-1000.0, "#d62728", "contact (clearance < 0)")]
    if margin > 0:
        bands.append((0.0, "#ff9f1c", f"0 to {m_mm:g} mm: inside the margin"))
    bands += [(m_mm, "#c7e9c0", f"{m_mm:g} to {m_mm + near_mm:g} mm"),
              (m_mm + near_mm, "#74c476", f"> {m_mm + near_mm:g} mm")]
    levels_mm = [b[0] for b in bands] + [1000.0]
    cmap = ListedColormap([b[1] for b in bands])
    norm = BoundaryNorm(levels_mm, cmap.N)
    # imshow wants rows = y: transpose so phi_a runs along x and phi_b along y
    im = ax.imshow(1e3 * tiled.T, origin="lower", extent=extent, cmap=cmap, norm=norm, interpolation="nearest")
    bar = fig.colorbar(im, ax=ax, shrink=0.8, spacing="uniform")
    bar.set_ticks([0.5 * (levels_mm[k] + levels_mm[k + 1]) for k in range(len(bands))])
    bar.set_ticklabels([b[2] for b in bands])
    bar.set_label("clearance [mm]")
    least = float(np.min(s))
    if least <= 0.0:
        ax.contour(grid, grid, tiled.T, levels=[0.0], colors="k", linewidths=0.8)
    if margin > 0 and least <= margin:
        ax.contour(grid, grid, tiled.T, levels=[margin], colors="k", linewidths=0.8, linestyles="--")
    a_max = design.amplitude_max
    if kind == "vertical":
        ratio = cert.obligation("B").details["largest_ratio_in_use"]
        draw_admissible(ax, design, kind, ratio=ratio)
        g = cert.gamma_max
        t = np.linspace(-_PI, _PI, 2)
        for slope, style, label in ((g["uncapped"], "-", f"gamma_max uncapped = {g['uncapped'] or 0:.3f} (B)"),
                                    (g["paper"], ":", f"the paper's gamma_max ~ {g['paper']:g} (B)")):
            if slope is not None:
                x = np.clip(t, -_PI / slope, _PI / slope)
                ax.plot(x, slope * x, "k" + style, lw=1.2, label=label)
        if g["capped"] is not None:
            gc = g["capped"]
            for p0, sgn in ((0.0, 1.0), (_PI, -1.0)):
                for half in (1, -1):
                    ax.plot([p0, p0 + sgn * half * a_max / gc], [p0, p0 + sgn * half * a_max], color="#9467bd",
                            lw=1.2, label=f"gamma_max capped = {gc:.3f} (B)" if (p0, half) == (0.0, 1) else None)
    else:
        draw_admissible(ax, design, kind)
    _draw_x_jump(ax, cert, kind)
    label_points(ax, [(o.id, o.witness["phi_a_rad"], o.witness["phi_b_rad"]) for o in cert.obligations
                      if o.witness and o.witness.get("pair") == kind and "phi_a_rad" in o.witness])
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    roles = {"vertical": ("front", "rear"), "horizontal": ("left", "right"),
             "diagonal-right": ("front-left", "rear-right"), "diagonal-left": ("front-right", "rear-left")}[kind]
    ax.set_xlabel(f"phi_a, {roles[0]} boat's motor angle [rad]")
    ax.set_ylabel(f"phi_b, {roles[1]} boat's motor angle [rad]")
    why = empty_reason(design, kind, least, margin)
    ax.set_title(f"{design.name}, {kind} pair: clearance [mm] over motor angles [rad]\n"
                 f"certificate: {cert.verdict.upper()} with {cert.transition} motors, margin {1e3 * margin:g} mm\n"
                 f"claims of this pair: {_pair_claims(cert, kind)}" + (f"\n{why}" if why else ""), fontsize=9)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
    fig.tight_layout()
    out = save_figure(fig, path, fmt=fmt, dpi=dpi)
    plt.close(fig)
    return out


def write_report(cert, out_dir, *, stem: str | None = None, fmt: str = "png", dpi: int = 150) -> list[Path]:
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
    fmt : {"png", "svg", "pdf"}
        File format of the figures.
    dpi : int
        Resolution of PNG figures.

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
        p = out / (f"{stem}-collision-{kind}.{fmt}" if stem else f"collision-{kind}.{fmt}")
        p = collision_figure(cert, kind, p, fmt=fmt, dpi=dpi)
        figures[kind] = p.name
        written.append(p)
    md = out / (f"{stem}.md" if stem else "report.md")
    md.write_text(markdown_report(cert, figures), encoding="utf-8")
    js = out / (f"{stem}.json" if stem else "certificate.json")
    js.write_text(json.dumps(cert.to_dict(), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return [js, md, *written]
