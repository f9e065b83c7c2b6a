"""``modboat-verify map | clearance | bench``: outputs, units, and exit 2 with one line on bad input."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from modboat_verify import TailDesign, collision_map, signed_clearance
from modboat_verify.cli import main
from modboat_verify.commands.geometry import contact_arc

PI = math.pi
RED = np.array([0xD6, 0x27, 0x28]) / 255.0  # the contact colour of the map


def run(capsys, *argv):
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def assert_bad_input(capsys, *argv, mentions: str):
    code, out, err = run(capsys, *argv)
    assert code == 2, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert mentions in lines[0], lines[0]


def red_fraction(png_path) -> float:
    import matplotlib.image as mpimg

    img = mpimg.imread(png_path)[..., :3]
    return float(np.mean(np.all(np.abs(img - RED) < 0.02, axis=-1)))


# ---------------------------------------------------------------- map


def test_map_writes_png_npz_and_summary(tmp_path, capsys):
    code, out, err = run(capsys, "map", "--pair", "vertical", "--n", "96", "--out", str(tmp_path / "m"))
    assert code == 0, err
    png = tmp_path / "m" / "map-modboat-vertical.png"
    npz = tmp_path / "m" / "map-modboat-vertical.npz"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with np.load(npz) as z:
        phi, grid = z["phi_rad"], z["clearance_m"]
        assert str(z["pair"]) == "vertical" and float(z["margin_m"]) == 0.0
        assert str(z["design_sha256"]) == TailDesign.modboat().content_hash()
    assert phi.shape == (96,) and grid.shape == (96, 96)
    # the file's orientation is the documented one: clearance_m[i, j] at (phi_rad[i], phi_rad[j])
    for i, j in ((3, 70), (50, 10), (95, 47)):
        assert grid[i, j] == pytest.approx(signed_clearance(None, "vertical", phi[i], phi[j]), abs=1e-12)
    frac = np.mean(grid <= 0)
    assert f"{100 * frac:.2f} % of the grid" in out
    assert f"least clearance: {1e3 * grid.min():.3f} mm" in out
    assert "contact extent: phi_a [" in out and "rad" in out
    assert red_fraction(png) > 0.02  # the contact region is drawn in red


def test_map_json_and_degrees(tmp_path, capsys):
    code, out, _ = run(capsys, "map", "--pair", "horizontal", "--n", "64", "--out", str(tmp_path), "--json",
                       "--margin-mm", "2")
    assert code == 0
    s = json.loads(out)
    m = collision_map(None, "horizontal", n=64, margin=0.002)
    assert s["fraction_in_contact"] == pytest.approx(m.fraction_in_contact)
    assert s["margin_m"] == pytest.approx(0.002)
    assert s["min_clearance_m"] == pytest.approx(m.clearance.min(), abs=1e-12)
    lo, hi = s["contact_arc_phi_a_rad"]
    assert 0 < lo < hi < PI  # left boat's tip to starboard (docs/conventions.md §2: positive phi turns the tip to +x)
    code, out, _ = run(capsys, "map", "--pair", "horizontal", "--n", "64", "--out", str(tmp_path), "--deg")
    assert code == 0 and "deg" in out and "rad" not in out.split("wrote")[0]


def test_map_contact_region_across_pi_is_reported_as_one_arc(tmp_path, capsys):
    code, out, _ = run(capsys, "map", "--n", "128", "--out", str(tmp_path), "--json")
    s = json.loads(out)
    lo, hi = s["contact_arc_phi_b_rad"]
    # vertical: the rear boat's tip points forward (phi_b ~ pi): one arc through pi, not all of (-pi, pi]
    assert lo < PI < hi and hi - lo < PI


def test_map_of_a_diagonal_pair_has_no_contact(tmp_path, capsys):
    code, out, _ = run(capsys, "map", "--pair", "diagonal-left", "--n", "64", "--out", str(tmp_path))
    assert code == 0
    assert "0.00 % of the grid" in out and "phi_a no contact" in out
    assert red_fraction(tmp_path / "map-modboat-diagonal-left.png") < 0.002  # the legend's swatch only


def test_map_reads_a_design_file(tmp_path, capsys):
    design = tmp_path / "fat.toml"
    design.write_text('name = "fat"\n[tail]\nprofile = "tent"\nr_t = 0.0762\nr_p = 0.017\ntheta_w = 0.8\n')
    code, out, _ = run(capsys, "map", str(design), "--n", "48", "--out", str(tmp_path), "--json")
    assert code == 0
    s = json.loads(out)
    expected = collision_map(TailDesign.from_toml(design), "vertical", n=48)
    assert s["design"] == "fat"
    assert s["fraction_in_contact"] == pytest.approx(expected.fraction_in_contact)
    assert s["fraction_in_contact"] > collision_map(None, "vertical", n=48).fraction_in_contact
    assert (tmp_path / "map-fat-vertical.png").exists()


@pytest.mark.parametrize(
    "argv, mentions",
    [
        (["--pair", "up"], "--pair='up'"),
        (["--n", "1"], "--n=1"),
        (["--n", "9000"], "--n=9000"),
        (["--margin-mm", "-1"], "--margin-mm '-1'"),
        (["--margin-mm", "nan"], "--margin-mm 'nan'"),
        (["--n", "ten"], "invalid int value"),
    ],
)
def test_map_bad_input_exits_2_with_one_line(tmp_path, capsys, argv, mentions):
    assert_bad_input(capsys, "map", "--out", str(tmp_path), *argv, mentions=mentions)


def test_map_bad_design_file_and_out(tmp_path, capsys):
    assert_bad_input(capsys, "map", str(tmp_path / "missing.toml"), "--out", str(tmp_path), mentions="cannot be read")
    bad = tmp_path / "bad.toml"
    bad.write_text("[tail]\ntheta_w = 4.0\n")
    assert_bad_input(capsys, "map", str(bad), "--out", str(tmp_path), mentions="theta_w=4.0")
    broken = tmp_path / "broken.toml"
    broken.write_text("[tail\n")
    assert_bad_input(capsys, "map", str(broken), "--out", str(tmp_path), mentions="not valid TOML")
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert_bad_input(capsys, "map", "--out", str(afile), mentions="not a directory")
    assert_bad_input(capsys, "map", mentions="--out")  # required


# ---------------------------------------------------------------- clearance


@pytest.mark.parametrize("pair, a, b", [("vertical", 0.0, 0.0), ("horizontal", 1.0, -2.0), ("diagonal-right", 0.7, -2.4)])
def test_clearance_prints_one_value_in_mm(capsys, pair, a, b):
    code, out, _ = run(capsys, "clearance", "--pair", pair, "--phi", str(a), str(b))
    assert code == 0
    value, unit = out.split()
    assert unit == "mm"
    assert float(value) == pytest.approx(1e3 * signed_clearance(None, pair, a, b), abs=1e-4)


def test_clearance_degrees_and_json(capsys):
    code, out, _ = run(capsys, "clearance", "--phi", "90", "-90", "--deg", "--pair", "horizontal", "--json")
    assert code == 0
    s = json.loads(out)
    assert s["phi_a_rad"] == pytest.approx(PI / 2) and s["phi_b_rad"] == pytest.approx(-PI / 2)
    assert s["clearance_m"] == pytest.approx(signed_clearance(None, "horizontal", PI / 2, -PI / 2))
    assert s["in_contact"] is True and s["clearance_m"] < 0  # tips facing each other
    assert 0 < s["kernel_error_bound_m"] < 1e-6
    _, rad_out, _ = run(capsys, "clearance", "--phi", str(PI / 2), str(-PI / 2), "--pair", "horizontal")
    _, deg_out, _ = run(capsys, "clearance", "--phi", "90", "-90", "--deg", "--pair", "horizontal")
    assert rad_out == deg_out


def test_clearance_reads_a_design_file(tmp_path, capsys):
    design = tmp_path / "disc.toml"
    design.write_text('[tail]\nprofile = "piecewise-linear"\nr_t = 0.0762\nknots = [[-3.141592653589793, 0.07], '
                      '[3.141592653589793, 0.07]]\n')
    code, out, _ = run(capsys, "clearance", str(design), "--pair", "horizontal", "--phi", "0.3", "2.0")
    assert code == 0
    assert float(out.split()[0]) == pytest.approx(1e3 * (2 * 0.0762 - 0.14), abs=1e-4)  # discs: pitch - 2 R


@pytest.mark.parametrize(
    "argv, mentions",
    [
        (["--phi", "nan", "0"], "--phi A=nan"),
        (["--phi", "0", "inf"], "--phi B=inf"),
        (["--phi", "inf", "0", "--deg"], "finite angle in deg"),
        (["--phi", "0", "zero"], "invalid float value"),
        (["--phi", "0"], "--phi"),
        (["--pair", "diagonal", "--phi", "0", "0"], "--pair='diagonal'"),
        ([], "--phi"),
    ],
)
def test_clearance_bad_input_exits_2_with_one_line(capsys, argv, mentions):
    assert_bad_input(capsys, "clearance", *argv, mentions=mentions)


def test_clearance_bad_design_file(tmp_path, capsys):
    bad = tmp_path / "neg.toml"
    bad.write_text("[tail]\nr_t = -0.07\n")
    assert_bad_input(capsys, "clearance", str(bad), "--phi", "0", "0", mentions="r_t=-0.07")


# ---------------------------------------------------------------- help and bench


@pytest.mark.parametrize("command, words", [("map", ["mm", "rad", "deg"]), ("clearance", ["mm", "rad", "deg"]),
                                            ("bench", ["us", "pair"])])
def test_help_explains_units(capsys, command, words):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for w in words:
        assert w in out, (command, w)


def test_bench_json(capsys):
    code, out, _ = run(capsys, "bench", "--pairs", "3000", "--baseline-pairs", "20", "--map-n", "32",
                       "--no-fresh-process", "--json")
    assert code == 0
    r = json.loads(out)
    for key in ("signed_clearance_us_per_pair", "collides_us_per_pair", "baseline_us_per_pair",
                "speedup_signed_clearance", "map_s"):
        assert r[key] > 0, key
    assert r["pairs"] == 3000 and r["baseline_pairs"] == 20 and r["map_n"] == 32
    assert r["baseline_contact_disagreements"] == 0  # the same pairs, so kernel and shapely agree on contact
    assert r["baseline_max_abs_difference_apart_m"] < 1e-5
    assert "fresh_process" not in r


def test_bench_bad_input(capsys):
    assert_bad_input(capsys, "bench", "--pairs", "0", mentions="--pairs=0")
    assert_bad_input(capsys, "bench", "--map-n", "1", mentions="--map-n=1")


def test_console_script_exit_code(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "modboat_verify", "clearance", "--phi", "nan", "0"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1


# ---------------------------------------------------------------- contact_arc


def test_contact_arc():
    n = 12
    phi = -PI + 2 * PI * np.arange(1, n + 1) / n  # 30 deg steps ending at 180 deg
    deg = lambda arc: [round(math.degrees(v)) for v in arc]  # noqa: E731
    assert contact_arc(np.zeros(n, bool), phi) is None
    assert deg(contact_arc(np.isin(np.arange(n), [2, 3, 4]), phi)) == [-90, -30]
    # across +-180: indices 10 (150 deg), 11 (180 deg), 0 (-150 deg) form one arc 150 -> 210 deg
    assert deg(contact_arc(np.isin(np.arange(n), [10, 11, 0]), phi)) == [150, 210]
    full = contact_arc(np.ones(n, bool), phi)
    assert full[1] - full[0] == pytest.approx(2 * PI * (n - 1) / n)
