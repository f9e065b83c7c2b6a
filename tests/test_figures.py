"""Figures: legends, colour bars, labelled regions, the admissible overlay, labels apart, one window, formats, units."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from modboat_verify import TailDesign, certify, collision_map  # noqa: E402
from modboat_verify.commands.geometry import plot_map  # noqa: E402
from modboat_verify.proof import figures  # noqa: E402
from modboat_verify.proof import report  # noqa: E402

PAPER = TailDesign.modboat()


@pytest.fixture(scope="module")
def cert():
    return certify(configurations=["L"])


@pytest.fixture
def captured(monkeypatch):
    """The figures a drawing function saves, kept open for inspection."""
    figs = []
    real = figures.save_figure

    def keep(fig, path, **kw):
        figs.append(fig)
        return real(fig, path, **kw)

    monkeypatch.setattr(figures, "save_figure", keep)
    monkeypatch.setattr(report, "save_figure", keep)
    monkeypatch.setattr(plt, "close", lambda *a, **k: None)
    yield figs
    monkeypatch.undo()
    plt.close("all")


def _texts(fig):
    ax = fig.axes[0]
    leg = ax.get_legend()
    return ax.get_title(), [t.get_text() for t in leg.get_texts()] if leg else []


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["vertical", "horizontal", "diagonal-right", "diagonal-left"])
def test_certificate_figures(cert, kind, captured, tmp_path):
    """Catches a figure without legend or colour bar, unlabelled checked regions, a title without units."""
    report.collision_figure(cert, kind, tmp_path / f"{kind}.png", n=128)
    (fig,) = captured
    title, legend = _texts(fig)
    assert len(fig.axes) == 2, "a colour bar: colour carries the clearance"
    assert "mm" in fig.axes[1].get_ylabel()
    assert any(t.startswith("admissible") for t in legend), legend
    assert "[mm]" in title and "[rad]" in title
    if kind.startswith("diagonal"):
        bound = 2 * math.sqrt(2) * PAPER.r_t - 2 * PAPER.r_max  # typed here from the claim's statement
        assert "claim D" in title and f"{1e3 * bound:.1f} mm" in title
    else:
        assert "no contact" not in title


@pytest.mark.parametrize("pair", ["vertical", "horizontal", "diagonal-left"])
def test_map_figures(pair, captured, tmp_path):
    plot_map(collision_map(None, pair, n=96), tmp_path / "m.png")
    (fig,) = captured
    title, legend = _texts(fig)
    assert len(fig.axes) == 2 and "mm" in fig.axes[1].get_ylabel()
    assert any(t.startswith("contact") for t in legend) and any(t.startswith("admissible") for t in legend)
    assert "rad" in title and "mm" in title
    assert ("claim D" in title) == pair.startswith("diagonal")


@pytest.mark.slow  # the module's certificate takes about 15 s to make
def test_map_and_certificate_share_one_window(cert, captured, tmp_path):
    """Catches a map drawn over (-pi, pi] while the certificate shows [-pi, 2 pi): the two would not overlay."""
    plot_map(collision_map(None, "vertical", n=128), tmp_path / "m.png")
    report.collision_figure(cert, "vertical", tmp_path / "c.png", n=128)
    a, b = (f.axes[0] for f in captured)
    h = 2 * math.pi / 128
    for lim_a, lim_b in ((a.get_xlim(), b.get_xlim()), (a.get_ylim(), b.get_ylim())):
        assert lim_a == pytest.approx(lim_b, abs=h)
        assert lim_a[0] == pytest.approx(-math.pi, abs=h) and lim_a[1] == pytest.approx(2 * math.pi, abs=h)


def test_the_overlay_is_the_set_the_controller_can_command():
    """Every vertex of the horizontal overlay is a centreline plus or minus at most A_max on each axis."""
    a_max = PAPER.amplitude_max
    for reg in figures.admissible_regions(PAPER, "horizontal"):
        for a, b in reg["vertices"]:
            assert min(abs(a), abs(a - math.pi)) <= a_max + 1e-12
            assert min(abs(b), abs(b - math.pi)) <= a_max + 1e-12
    # column pairs: one centreline, amplitudes in ratio between 1 and the largest in use
    r = figures.largest_column_ratio(PAPER)
    assert r == pytest.approx(max(max(PAPER.gamma), 1.0 / 0.72, 0.72 / 0.67))
    regs = figures.admissible_regions(PAPER, "vertical")
    assert len(regs) == 4
    for reg in regs:  # each fan has its apex on the diagonal, at a shared centreline
        v = reg["vertices"]
        assert any(a == b and a in (0.0, math.pi) for a, b in v)


def test_witness_labels_do_not_overlap(tmp_path):
    fig, ax = plt.subplots()
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    pts = [("H", 0.0, 0.0), ("X", 0.01, 0.0), ("V", 0.2, 0.05), ("R", 0.25, 0.3), ("B", -0.2, 0.1)]
    figures.label_points(ax, pts)
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(r) for t in ax.texts]
    assert sorted(t.get_text() for t in ax.texts) == ["B", "H, X", "R", "V"]  # H and X coincide: one label
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (ax.texts[i].get_text(), ax.texts[j].get_text())
    plt.close(fig)


@pytest.mark.parametrize(("fmt", "magic"), [("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_formats(fmt, magic, tmp_path, capsys):
    from modboat_verify.cli import main

    assert main(["map", "--pair", "horizontal", "--n", "32", "--out", str(tmp_path), "--format", fmt]) == 0
    assert (tmp_path / f"map-modboat-horizontal.{fmt}").read_bytes()[:len(magic)] == magic


def test_dpi_sets_the_resolution(tmp_path, capsys):
    import matplotlib.image as mpimg

    from modboat_verify.cli import main

    widths = []
    for dpi in (50, 100):
        d = tmp_path / str(dpi)
        assert main(["map", "--n", "32", "--out", str(d), "--dpi", str(dpi)]) == 0
        widths.append(mpimg.imread(d / "map-modboat-vertical.png").shape[1])
    assert widths[1] == pytest.approx(2 * widths[0], rel=0.02)


@pytest.mark.parametrize("argv", [["--dpi", "5"], ["--dpi", "x"], ["--format", "jpg"]])
def test_bad_figure_options_exit_2(argv, tmp_path, capsys):
    from modboat_verify.cli import main

    with pytest.raises(SystemExit) as e:
        main(["map", "--out", str(tmp_path), *argv])
    assert e.value.code == 2


def test_save_figure_checks_its_arguments(tmp_path):
    fig, _ = plt.subplots()
    with pytest.raises(ValueError, match="jpg"):
        figures.save_figure(fig, tmp_path / "a.jpg")
    with pytest.raises(ValueError, match="dpi"):
        figures.save_figure(fig, tmp_path / "a.png", dpi=0)
    assert figures.save_figure(fig, tmp_path / "a", fmt="svg").suffix == ".svg"
    plt.close(fig)


@pytest.mark.slow  # the module's certificate takes about 15 s to make
def test_report_figures_follow_the_format(cert, tmp_path):
    written = report.write_report(cert, tmp_path, fmt="svg", dpi=60)
    svgs = [p for p in written if p.suffix == ".svg"]
    assert len(svgs) == 4 and all(p.exists() for p in svgs)
    md = (tmp_path / "report.md").read_text()
    assert "collision-vertical.svg" in md and ".png" not in md


@pytest.mark.parametrize("argv", [["map", "--out", "d"], ["certify", "--out", "d"], ["sim", "L", "--protocol", "yaw-step"],
                                  ["sweep", "--out", "d", "--vary", "r_p=0.01:0.02:3"]])
def test_every_figure_command_takes_dpi(argv):
    from modboat_verify.cli import build_parser

    assert build_parser().parse_args(argv + ["--dpi", "200"]).dpi == 200


# ---------------------------------------------------------------------- what a newcomer reads off a figure
@pytest.mark.slow  # the module's certificate takes about 15 s to make
@pytest.mark.parametrize("kind, claims", [("vertical", ["V holds", "B holds", "R holds"]),
                                          ("horizontal", ["H holds"]), ("diagonal-left", ["D holds"])])
def test_every_certificate_figure_states_the_verdict(cert, kind, claims, captured, tmp_path):
    report.collision_figure(cert, kind, tmp_path / f"{kind}.png", n=128)
    title, _ = _texts(captured[0])
    assert f"certificate: {cert.verdict.upper()} with {cert.transition} motors" in title
    for c in claims:
        assert c in title, title


def _bands_in_picture(fig):
    """The colour bar's bands and, for each, whether any pixel of the map lies in it."""
    im = fig.axes[0].images[0]
    data = np.ma.getdata(im.get_array())
    edges = im.norm.boundaries
    labels = [t.get_text() for t in fig.axes[1].get_yticklabels()]
    seen = [bool(np.any((data >= lo) & (data < hi))) for lo, hi in zip(edges[:-1], edges[1:])]
    return labels, seen


@pytest.mark.slow  # the module's certificate takes about 15 s to make
@pytest.mark.parametrize("margin_mm", [0.0, 2.0])
def test_every_colour_bar_band_appears_in_the_map(cert, margin_mm, captured, tmp_path):
    """Catches a band of the colour bar that no pixel can take (the old '0 (touching)' band at margin 0)."""
    import dataclasses

    c = dataclasses.replace(cert, margin_m=margin_mm / 1e3)
    report.collision_figure(c, "vertical", tmp_path / "v.png", n=256)
    labels, seen = _bands_in_picture(captured[0])
    assert len(labels) == (4 if margin_mm else 3) and all(seen), (labels, seen)
    assert not any("touching" in t for t in labels)


@pytest.mark.slow  # the module's certificate takes about 15 s to make
@pytest.mark.parametrize("kind", ["diagonal-right", "diagonal-left"])
def test_diagonal_figures_name_claim_d(cert, kind, captured, tmp_path):
    report.collision_figure(cert, kind, tmp_path / f"{kind}.png", n=64)
    _, legend = _texts(captured[0])
    (adm,) = [t for t in legend if t.startswith("admissible")]
    assert adm.endswith("(D)"), adm


@pytest.mark.slow  # the module's certificate takes about 15 s to make
def test_the_x_witness_is_drawn_inside_the_jump_that_reaches_it(cert, captured, tmp_path):
    from matplotlib.patches import Polygon

    x = cert.obligation("X")
    kind = x.witness["pair"]
    report.collision_figure(cert, kind, tmp_path / "x.png", n=64)
    ax = captured[0].axes[0]
    jumps = [p for p in ax.patches if isinstance(p, Polygon) and p.get_label().startswith("jump reaching the X")]
    assert len(jumps) == 1
    assert x.witness["region"] in jumps[0].get_label()
    pt = (x.witness["phi_a_rad"], x.witness["phi_b_rad"])
    xy = jumps[0].get_xy()
    from matplotlib.path import Path as MplPath

    assert MplPath(xy).contains_point(pt) or _on_boundary(xy, pt), (xy, pt)


def _on_boundary(xy, pt, tol=1e-6):
    """Whether ``pt`` lies on an edge of the closed polygon ``xy`` (an independent-motor box has its witness there)."""
    p = np.array(pt)
    for a, b in zip(xy[:-1], xy[1:]):
        d = b - a
        t = np.clip(np.dot(p - a, d) / max(np.dot(d, d), 1e-300), 0.0, 1.0)
        if np.linalg.norm(a + t * d - p) < tol:
            return True
    return False


def test_the_sweep_legend_covers_no_grid_point(tmp_path, monkeypatch):
    from types import SimpleNamespace

    from modboat_verify.design_tools.sweep import parse_axis
    from modboat_verify.design_tools.sweep_map import sweep_figure

    axes = [parse_axis("r_p=0.010:0.0185:4"), parse_axis("theta_w=0.4:1.2:5")]
    pts = [{"verdict": ("safe", "unsafe", "undecided", "invalid")[(i * 5 + j) % 4],
            "least_margin_m": None if (i * 5 + j) % 4 == 3 else 1e-3 * (j - 2)} for i in range(4) for j in range(5)]
    res = SimpleNamespace(axes=axes, points=pts, boundaries=[],
                          spec={"design_name": "modboat", "obligations": ["H"], "margin_m": 0.0,
                                "transition": "synchronized"})
    monkeypatch.setattr(plt, "close", lambda *a, **k: None)
    sweep_figure(res, tmp_path / "map", dpi=60)
    fig = plt.figure(plt.get_fignums()[-1])
    fig.canvas.draw()
    ax = fig.axes[0]
    box = ax.get_legend().get_window_extent()
    xs, ys = np.meshgrid(axes[1].values, axes[0].values)
    disp = ax.transData.transform(np.column_stack([xs.ravel(), ys.ravel()]))
    assert not any(box.contains(x, y) for x, y in disp)
    plt.close("all")
