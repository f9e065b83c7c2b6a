"""TailDesign: the paper's design, validation of every invalid class, file errors, replace and round trips.

Expected values come from docs/conventions.md §3-§4 and the paper, typed here by hand; the
outline radius is checked against the formula of docs/conventions.md §3 written out in this file.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, note
from hypothesis import strategies as st

from modboat_verify import DesignError, TailDesign
from modboat_verify.errors import ModboatVerifyError

REPO = Path(__file__).resolve().parents[1]
PAPER_FILE = REPO / "geometry" / "modboat.toml"
PI = math.pi


def spec_tent_radius(delta, r_t, r_p, theta_w):
    """docs/conventions.md §3, written out independently: r = r_t + r_p (1 - |wrap(delta)| / theta_w)."""
    d = np.angle(np.exp(1j * np.asarray(delta, dtype=float)))  # wrap to [-pi, pi]
    return r_t + r_p * (1.0 - np.abs(d) / theta_w)


def toml_text(sections: dict) -> str:
    """A minimal TOML writer for tests (tables of numbers, strings, booleans and lists)."""

    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    out = []
    for name, table in sections.items():
        out.append(f"[{name}]")
        out.extend(f"{k} = {val(v)}" for k, v in table.items())
        out.append("")
    return "\n".join(out)


# ---------------------------------------------------------------- the paper's design


def test_paper_file_equals_embedded_design():
    from_file = TailDesign.from_toml(PAPER_FILE)
    embedded = TailDesign.modboat()
    assert from_file == embedded
    assert from_file.content_hash() == embedded.content_hash()


def test_paper_values_match_spec(paper_design):
    d = paper_design
    assert (d.profile, d.r_t, d.r_p, d.theta_w) == ("tent", 0.0762, 0.015, 0.62)
    assert d.r_max == pytest.approx(0.0762 + 0.015)
    assert d.pitch == pytest.approx(2 * 0.0762)
    assert (d.period_s, d.amplitude_max, d.amplitude_deadzone) == (1.5, 2.5, 0.75)
    assert d.thrust_slope_is_estimate is True
    assert d.alpha == (1.0, 0.72, 0.67)
    assert d.gamma == (1.0, 1.49, 1.07)
    assert (d.mass, d.inertia) == (0.66, 0.00205)
    assert (d.k_pv, d.k_dv, d.k_ptheta, d.k_dtheta) == (0.6, 0.1, 1.0, 0.2)
    assert d.drag_c_l == (2.48, 4.67, 7.00, 9.75, 13.7)
    assert d.drag_c_r == pytest.approx((0.00040, 0.00650, 0.0320, 0.107, 0.307))


def test_paper_radius_follows_spec_formula(paper_design):
    delta = np.linspace(-3 * PI, 3 * PI, 2001)
    np.testing.assert_allclose(paper_design.radius(delta), spec_tent_radius(delta, 0.0762, 0.015, 0.62), atol=1e-15)
    # landmarks named in docs/conventions.md §3: tip, +-theta_w, opposite the tip
    assert paper_design.radius(0.0) == pytest.approx(0.0912)
    assert paper_design.radius(0.62) == pytest.approx(0.0762)
    assert paper_design.radius(-0.62) == pytest.approx(0.0762)
    assert paper_design.radius(PI) == pytest.approx(0.0762 + 0.015 * (1 - PI / 0.62))


def test_only_tail_given_defaults_to_paper(tmp_path):
    p = tmp_path / "wide.toml"
    p.write_text('[tail]\nprofile = "tent"\nr_t = 0.08\nr_p = 0.01\ntheta_w = 0.5\n')
    d = TailDesign.from_toml(p)
    paper = TailDesign.modboat()
    assert (d.r_t, d.r_p, d.theta_w) == (0.08, 0.01, 0.5)
    assert d.name == "wide"
    for f in ("period_s", "amplitude_max", "alpha", "gamma", "mass", "inertia", "drag_c_l", "k_pv"):
        assert getattr(d, f) == getattr(paper, f), f


def test_design_is_immutable(paper_design):
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper_design.r_t = 0.1  # type: ignore[misc]


def test_alpha_gamma_lookup_hold_last(paper_design):
    assert [paper_design.alpha_of(k) for k in (1, 2, 3, 4, 9)] == [1.0, 0.72, 0.67, 0.67, 0.67]
    assert [paper_design.gamma_of(k) for k in (1, 2, 3, 7)] == [1.0, 1.49, 1.07, 1.07]
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(DesignError, match=re.escape(f"k={bad!r}")):
            paper_design.alpha_of(bad)
        with pytest.raises(DesignError, match=re.escape(f"k={bad!r}")):
            paper_design.gamma_of(bad)


# ---------------------------------------------------------------- invalid designs

TENT = {"profile": "tent", "r_t": 0.0762, "r_p": 0.015, "theta_w": 0.62}
KNOTS_OK = [[-PI, 0.05], [0.0, 0.09], [PI, 0.05]]


def _pl(knots):
    return {"tail": {"profile": "piecewise-linear", "r_t": 0.0762, "knots": knots}}


# (case id, design sections, field named in the message, value named in the message)
INVALID = [
    # non-positive radius anywhere
    ("r_t zero", {"tail": {**TENT, "r_t": 0.0}}, "r_t", "0.0"),
    ("r_t negative", {"tail": {**TENT, "r_t": -0.05}}, "r_t", "-0.05"),
    ("r_p negative", {"tail": {**TENT, "r_p": -0.001}}, "r_p", "-0.001"),
    ("radius opposite tip", {"tail": {**TENT, "theta_w": 0.1}}, "theta_w", "0.1"),
    ("radius opposite tip, big r_p", {"tail": {**TENT, "r_p": 0.2, "theta_w": 1.0}}, "r_p", "0.2"),
    ("knot radius zero", _pl([[-PI, 0.05], [0.0, 0.0], [PI, 0.05]]), "knots[1].r", "0.0"),
    ("knot radius negative", _pl([[-PI, -0.01], [0.0, 0.09], [PI, -0.01]]), "knots[0].r", "-0.01"),
    ("pl r_t zero", {"tail": {"profile": "piecewise-linear", "r_t": 0, "knots": KNOTS_OK}}, "r_t", "0"),
    # theta_w outside (0, pi]
    ("theta_w zero", {"tail": {**TENT, "theta_w": 0.0}}, "theta_w", "0.0"),
    ("theta_w negative", {"tail": {**TENT, "theta_w": -0.62}}, "theta_w", "-0.62"),
    ("theta_w above pi", {"tail": {**TENT, "theta_w": 3.2}}, "theta_w", "3.2"),
    ("theta_w just above pi", {"tail": {**TENT, "theta_w": PI + 1e-9}}, "theta_w", repr(PI + 1e-9)),
    # non-finite
    ("r_t nan", {"tail": {**TENT, "r_t": math.nan}}, "r_t", "nan"),
    ("theta_w inf", {"tail": {**TENT, "theta_w": math.inf}}, "theta_w", "inf"),
    ("period inf", {"waveform": {"period_s": math.inf}}, "period_s", "inf"),
    # unknown keys, sections, profile
    ("unknown tail key", {"tail": {**TENT, "r_q": 0.01}}, "r_q", "r_q"),
    ("knots on a tent", {"tail": {**TENT, "knots": KNOTS_OK}}, "knots", "tent"),
    ("unknown profile", {"tail": {"profile": "spline", "r_t": 0.07}}, "profile", "spline"),
    ("unknown section", {"tails": {"r_t": 0.07}}, "tails", "tails"),
    ("unknown waveform key", {"waveform": {"period": 1.5}}, "period", "period"),
    ("unknown wake rule", {"wake": {"beyond_table": "extrapolate"}}, "beyond_table", "extrapolate"),
    # wrong types
    ("r_t string", {"tail": {**TENT, "r_t": "0.0762"}}, "r_t", "'0.0762'"),
    ("r_t bool", {"tail": {**TENT, "r_t": True}}, "r_t", "True"),
    ("theta_w list", {"tail": {**TENT, "theta_w": [0.62]}}, "theta_w", "[0.62]"),
    ("section not a table", {"tail": 0.0762}, "tail", "0.0762"),
    ("knots not a list", _pl("many"), "knots", "'many'"),
    ("one knot", _pl([[0.0, 0.09]]), "knots", "0.09"),
    ("knot not a pair", _pl([[-PI, 0.05], [0.0, 0.09, 1.0], [PI, 0.05]]), "knots[1]", "1.0"),
    ("knot delta string", _pl([[-PI, 0.05], ["0", 0.09], [PI, 0.05]]), "knots[1].delta", "'0'"),
    ("estimate flag string", {"thrust": {"slope_is_estimate": "yes"}}, "slope_is_estimate", "'yes'"),
    ("alpha scalar", {"wake": {"alpha": 0.7}}, "alpha", "0.7"),
    ("alpha entry string", {"wake": {"alpha": [1.0, "0.7"]}}, "alpha[1]", "'0.7'"),
    ("mass string", {"boat": {"mass_kg": "heavy"}}, "mass_kg", "'heavy'"),
    ("drag too short", {"drag": {"c_l_kg_per_m": [2.48]}}, "c_l_kg_per_m", "2.48"),
    # knots out of order
    ("knots descending", _pl([[PI, 0.05], [0.0, 0.09], [-PI, 0.05]]), "knots[1].delta", "0.0"),
    ("knots repeated", _pl([[-1.0, 0.05], [0.5, 0.09], [0.5, 0.08], [2.0, 0.05]]), "knots[2].delta", "0.5"),
    ("knot delta beyond pi", _pl([[-PI, 0.05], [0.0, 0.09], [3.5, 0.05]]), "knots[2].delta", "3.5"),
    ("seam radii differ", _pl([[-PI, 0.05], [0.0, 0.09], [PI, 0.06]]), "knots", "0.06"),
    # other sections' values
    ("period zero", {"waveform": {"period_s": 0.0}}, "period_s", "0.0"),
    ("deadzone above cap", {"waveform": {"amplitude_deadzone_rad": 2.6}}, "amplitude_deadzone_rad", "2.6"),
    ("cap above pi", {"waveform": {"amplitude_max_rad": 3.5}}, "amplitude_max_rad", "3.5"),
    ("alpha above one", {"wake": {"alpha": [1.0, 1.2]}}, "alpha", "1.2"),
    ("gamma zero", {"wake": {"gamma": [1.0, 0.0]}}, "gamma[1]", "0.0"),
    ("negative gain", {"gains": {"k_pv": -0.6}}, "k_pv", "-0.6"),
]


@pytest.mark.parametrize("data, field, value", [c[1:] for c in INVALID], ids=[c[0] for c in INVALID])
def test_invalid_design_raises_naming_field_and_value(data, field, value):
    with pytest.raises(DesignError) as info:
        TailDesign.from_dict(data)
    msg = str(info.value)
    assert field in msg, msg
    assert value in msg, msg
    # the error hierarchy: a caller may catch either
    assert isinstance(info.value, ValueError) and isinstance(info.value, ModboatVerifyError)


@pytest.mark.parametrize("data, field, value", [c[1:] for c in INVALID], ids=[c[0] for c in INVALID])
def test_invalid_design_file_raises_the_same(tmp_path, data, field, value):
    """The same invalid values reach the same error through a design file (TOML has nan and inf)."""
    if not all(isinstance(t, dict) for t in data.values()):
        pytest.skip("a scalar section cannot be written as a TOML table")
    text = toml_text(data)  # repr(nan) and repr(inf) are TOML's spellings too
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(DesignError) as info:
        TailDesign.from_toml(p)
    assert field in str(info.value), str(info.value)


def test_theta_w_pi_is_allowed():
    d = TailDesign.from_dict({"tail": {**TENT, "theta_w": PI}})
    assert d.theta_w == PI
    assert d.radius(PI) == pytest.approx(0.0762)


def test_piecewise_linear_without_knots_raises():
    with pytest.raises(DesignError, match="knots"):
        TailDesign.from_dict({"tail": {"profile": "piecewise-linear", "r_t": 0.0762}})


def test_from_dict_rejects_non_table():
    with pytest.raises(DesignError, match=re.escape("[1, 2]")):
        TailDesign.from_dict([1, 2])


# ---------------------------------------------------------------- design files that cannot be read


def test_from_toml_missing_file(tmp_path):
    p = tmp_path / "nope.toml"
    with pytest.raises(DesignError, match=re.escape(str(p))):
        TailDesign.from_toml(p)


def test_from_toml_directory(tmp_path):
    with pytest.raises(DesignError, match="cannot be read"):
        TailDesign.from_toml(tmp_path)


def test_from_toml_not_utf8(tmp_path):
    p = tmp_path / "latin.toml"
    p.write_bytes(b"[tail]\nr_t = 0.07 # \xe9\xff\n")
    with pytest.raises(DesignError, match="cannot be read"):
        TailDesign.from_toml(p)


@pytest.mark.parametrize(
    "text",
    ["[tail\nr_t = 0.07\n", "[tail]\nr_t = \n", "[tail]\nr_t = 0.07\nr_t = 0.08\n", "r_t 0.07\n"],
    ids=["unclosed header", "missing value", "duplicate key", "no equals"],
)
def test_from_toml_malformed(tmp_path, text):
    p = tmp_path / "broken.toml"
    p.write_text(text)
    with pytest.raises(DesignError, match="not valid TOML"):
        TailDesign.from_toml(p)


def test_from_toml_name_must_be_string(tmp_path):
    p = tmp_path / "named.toml"
    p.write_text("name = 3\n[tail]\nr_t = 0.07\n")
    with pytest.raises(DesignError, match=re.escape("name=3")):
        TailDesign.from_toml(p)


def test_from_toml_name_from_file_or_stem(tmp_path):
    p = tmp_path / "my-tail.toml"
    p.write_text('[tail]\nr_t = 0.07\n')
    assert TailDesign.from_toml(p).name == "my-tail"
    p.write_text('name = "fin"\n[tail]\nr_t = 0.07\n')
    assert TailDesign.from_toml(p).name == "fin"


# ---------------------------------------------------------------- replace and round trips


def test_replace_changes_only_what_it_names(paper_design):
    d = paper_design.replace(tail={"r_p": 0.017}, wake={"gamma": [1.0, 2.1, 1.07]})
    assert d.r_p == 0.017 and d.r_max == pytest.approx(0.0932)
    assert d.gamma == (1.0, 2.1, 1.07)
    assert d.alpha == paper_design.alpha and d.theta_w == paper_design.theta_w
    assert paper_design.r_p == 0.015  # the original is untouched
    assert d.content_hash() != paper_design.content_hash()


def test_replace_revalidates(paper_design):
    with pytest.raises(DesignError, match="theta_w"):
        paper_design.replace(tail={"theta_w": 4.0})
    with pytest.raises(DesignError, match="unknown design section"):
        paper_design.replace(tails={"r_t": 0.07})
    with pytest.raises(DesignError, match="must be a dict"):
        paper_design.replace(tail=0.07)


def test_replace_to_piecewise_linear(paper_design):
    d = paper_design.replace(tail={"profile": "piecewise-linear", "r_t": 0.0762, "knots": KNOTS_OK})
    assert d.profile == "piecewise-linear" and d.r_p is None and d.theta_w is None
    assert d.r_max == 0.09 and d.r_min == 0.05


def test_tent_equals_its_piecewise_linear_twin(paper_design):
    r_back = 0.0762 + 0.015 * (1 - PI / 0.62)
    twin = TailDesign.piecewise_linear([(-PI, r_back), (0.0, 0.0912), (PI, r_back)])
    delta = np.linspace(-PI, PI, 997)
    np.testing.assert_allclose(twin.radius(delta), paper_design.radius(delta), atol=1e-15)
    np.testing.assert_allclose(np.array(twin.knots), np.array(paper_design.knots), atol=1e-15)


def test_round_trip_through_sections_and_toml(tmp_path, paper_design):
    for d in (paper_design, TailDesign.piecewise_linear([(-2.0, 0.06), (0.1, 0.085), (1.5, 0.07)], name="x")):
        again = TailDesign.from_dict(d.to_sections(), name=d.name)
        assert again == d
        p = tmp_path / f"{d.name}.toml"
        p.write_text(f"name = {json.dumps(d.name)}\n" + toml_text(d.to_sections()))
        assert TailDesign.from_toml(p) == d
        blob = json.loads(json.dumps(d.to_dict()))
        assert blob["sha256"] == d.content_hash()


def test_content_hash_ignores_name(paper_design):
    renamed = TailDesign.from_dict(paper_design.to_sections(), name="other")
    assert renamed.content_hash() == paper_design.content_hash()
    assert renamed != paper_design  # the name is still part of the value


def test_knots_near_pi_snap_to_pi():
    d = TailDesign.piecewise_linear([(-PI + 1e-12, 0.05), (0.0, 0.09), (PI - 1e-12, 0.05)])
    assert d.knots[0][0] == -PI and d.knots[-1][0] == PI


# ---------------------------------------------------------------- properties


@given(
    r_t=st.floats(0.03, 0.2),
    r_p=st.floats(0.0, 0.05),
    theta_w=st.floats(0.05, PI),
    delta=st.floats(-10.0, 10.0),
)
def test_tent_radius_matches_spec_or_is_rejected(r_t, r_p, theta_w, delta):
    """Catches a tent radius that departs from docs/conventions.md §3, or a non-positive outline that is accepted."""
    r_back = r_t + r_p * (1 - PI / theta_w)
    note(f"r_back={r_back}")
    if r_back <= 0:
        with pytest.raises(DesignError, match="positive everywhere"):
            TailDesign.from_dict({"tail": {"profile": "tent", "r_t": r_t, "r_p": r_p, "theta_w": theta_w}})
        return
    d = TailDesign.from_dict({"tail": {"profile": "tent", "r_t": r_t, "r_p": r_p, "theta_w": theta_w}})
    assert d.radius(delta) == pytest.approx(float(spec_tent_radius(delta, r_t, r_p, theta_w)), abs=1e-12)
    assert d.r_max == pytest.approx(r_t + r_p)
    assert d.r_min > 0


@st.composite
def knot_lists(draw):
    n = draw(st.integers(2, 7))
    deltas = sorted(draw(st.lists(st.floats(-3.1, 3.1), min_size=n, max_size=n, unique=True)))
    radii = draw(st.lists(st.floats(0.02, 0.12), min_size=n, max_size=n))
    return list(zip(deltas, radii))


@given(knots=knot_lists(), delta=st.floats(-10.0, 10.0))
def test_piecewise_radius_interpolates_knots_periodically(knots, delta):
    """Catches a profile that misses its knots, leaves [min r, max r], or is not 2 pi periodic."""
    if any(b[0] - a[0] < 1e-3 for a, b in zip(knots, knots[1:])):
        return  # near-vertical pieces turn angle rounding into radius error; ordering is tested elsewhere
    d = TailDesign.piecewise_linear(knots)
    for k_delta, k_r in knots:
        assert d.radius(k_delta) == pytest.approx(k_r, abs=1e-12)
    r = d.radius(delta)
    assert min(k[1] for k in knots) - 1e-12 <= r <= max(k[1] for k in knots) + 1e-12
    assert d.radius(delta + 2 * PI) == pytest.approx(r, abs=1e-9)
    assert d.r_max == max(k[1] for k in knots)
