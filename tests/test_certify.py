"""certify(): the certificate, the configuration sweep, polyomino counts, the CLI's exit codes, the committed certificate."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from modboat_verify import Lattice, TailDesign
from modboat_verify.proof.certificate import SCHEMA_VERSION
from modboat_verify.proof.configurations import SweepSettings, sweep_configuration
from modboat_verify.proof.certification import certify
from modboat_verify.kernel.checker import PairChecker
from modboat_verify.cli import main
from modboat_verify.kernel.reference import reference_clearance

from _certdiff import differences, strip_timings  # tests/_certdiff.py: the comparison .ci/certificate-diff makes too

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "proofs" / "certificates" / "modboat.json"
COARSE = SweepSettings(directions=6, magnitudes=(0.5, 4.0), random_jumps=0)
# OEIS A001168, typed in here rather than read from the code under test
FIXED_POLYOMINOES = {1: 1, 2: 2, 3: 6, 4: 19, 5: 63}


@pytest.fixture(scope="module")
def small_cert():
    # the verdict under synchronized motors (the paper design's own declaration, independent, fails X: below)
    return certify(configurations=["square", "L"], named_sweep=COARSE, tol=1e-5, precision=1e-3,
                   transition="synchronized")


@pytest.mark.slow
def test_certificate_has_the_fields_of_the_schema(small_cert):
    d = small_cert.to_dict()
    for key in ("schema", "verdict", "design", "tool_version", "margin_m", "gamma_max", "obligations", "findings",
                "configurations", "timings_s", "rigour"):
        assert key in d, key
    assert d["schema"] == SCHEMA_VERSION
    assert d["design"]["sha256"] == TailDesign.modboat().content_hash()
    assert [o["id"] for o in d["obligations"]] == ["H", "V", "A", "B", "D", "K", "X", "R"]
    for o in d["obligations"]:
        assert {"id", "holds", "min_clearance_m", "witness", "method", "bound"} <= set(o)
    assert set(d["gamma_max"]) >= {"uncapped", "capped"}
    assert d["configurations"]["certified"] == 2
    json.loads(small_cert.to_json())  # strict JSON (no NaN / inf literals)


def test_paper_design_is_safe_with_findings(small_cert):
    assert small_cert.verdict == "safe"
    ids = {f.id for f in small_cert.findings}
    assert {"K", "B", "X", "R"} <= ids  # table mismatch, 1.9 vs ours, independent jumps, reverse wake order
    text = small_cert.summary()
    assert "verdict: SAFE" in text and "gamma_max" in text


@pytest.mark.slow
def test_default_verdict_names_the_declared_model_and_its_tolerances_and_x_is_reported_under_every_model():
    cert = certify(configurations=["square"], named_sweep=COARSE, tol=1e-4, precision=1e-2,
                   tolerance_precision_s=4e-3)
    assert cert.transition == "phase-locked" and cert.motor_model_source == "declared"
    assert cert.verdict == "safe" and cert.obligation("X").holds
    d = cert.to_dict()
    assert d["transition"] == "phase-locked" and d["transition_source"] == "declared"
    assert {m: r["holds"] for m, r in d["x_by_model"].items()} == {
        "synchronized": True, "equal-speed": True, "independent": False, "phase-locked": True}
    text = cert.summary()
    assert "verdict: SAFE with phase-locked (slew 10.47 rad/s, start skew <= 10 ms, clock offset <= 10 ms)" in text
    tol = d["tolerances"]
    for key in ("start_skew_s", "clock_offset_s"):
        t = tol[key]
        assert 0.01 < t["safe_up_to"] < t["unsafe_at"] <= t["safe_up_to"] + 4e-3 and t["declared_within"]
        assert t["binding"]["witness_clearance_m"] <= 0.0 and t["binding"]["region"]
    assert "start skew   X holds up to" in text and "ms at 10.5 rad/s" in " ".join(tol["hints"])
    ind = certify(configurations=["square"], named_sweep=COARSE, tol=1e-4, precision=1e-2,
                  transition="independent")
    assert ind.verdict == "unsafe" and ind.motor_model_source == "given" and ind.tolerances is None
    bare = certify(TailDesign.from_dict({"tail": {"r_t": 0.0762}}), configurations=["square"], named_sweep=COARSE,
                   tol=1e-4, precision=1e-2)
    assert bare.transition == "independent" and bare.motor_model_source == "assumed"
    assert "assumed: the design declares no motor model" in bare.summary()


@pytest.mark.slow
def test_gamma_above_gamma_max_makes_the_design_unsafe():
    cert = certify(gammas=[1.0, 3.2, 1.07], configurations=["square"], named_sweep=COARSE, tol=1e-4, precision=1e-2)
    assert cert.verdict == "unsafe"
    assert not cert.obligation("V").holds and not cert.obligation("B").holds
    w = cert.obligation("V").witness
    assert reference_clearance(cert.design, "vertical", w["phi_a_rad"], w["phi_b_rad"]) <= 1e-6


@pytest.mark.slow
def test_long_tail_fails_d_with_a_witness():
    long_tail = TailDesign.piecewise_linear([(-math.pi, 0.05), (-0.3, 0.07), (0.0, 0.14), (0.3, 0.07), (math.pi, 0.05)])
    cert = certify(long_tail, configurations=["square"], named_sweep=COARSE, tol=1e-4, precision=1e-2)
    d = cert.obligation("D")
    assert not d.holds and cert.verdict == "unsafe"
    assert reference_clearance(long_tail, d.witness["pair"], d.witness["phi_a_rad"], d.witness["phi_b_rad"]) <= 1e-6


def test_independent_jump_counterexample_is_concrete(small_cert):
    f = next(f for f in small_cert.findings if f.id == "X")
    ce = f.data["counterexample"]
    kind, a_id, b_id = ce["pair"]
    # rebuild the pair's boundary angles from the two commands and check the witness lies in their rectangle
    def bnd(cmd, boat_id):
        b = next(b for b in cmd["boats"] if b["id"] == boat_id)
        return b["phi0"] + math.cos(b["phi0"]) * b["amplitude"]

    pa, pb = bnd(ce["from"], a_id), bnd(ce["from"], b_id)
    qa, qb = bnd(ce["to"], a_id), bnd(ce["to"], b_id)
    assert min(pa, qa) - 1e-9 <= ce["phi_a_rad"] <= max(pa, qa) + 1e-9
    assert min(pb, qb) - 1e-9 <= ce["phi_b_rad"] <= max(pb, qb) + 1e-9
    assert reference_clearance(TailDesign.modboat(), kind, ce["phi_a_rad"], ce["phi_b_rad"]) < 0


def test_sweep_reports_a_reachable_least_clearance():
    d = TailDesign.modboat()
    s = sweep_configuration(Lattice.from_file("parallel-2"), d, PairChecker(d), settings=COARSE)
    e = s["kinds"]["horizontal"]["cycle"]
    ce = e["counterexample"]
    # the least clearance is attained at the reported angles (shapely agrees to the kernel's precision)
    assert reference_clearance(d, "horizontal", ce["phi_a_rad"], ce["phi_b_rad"]) == pytest.approx(
        e["least_found_m"], abs=1e-6)
    assert s["unsafe"] == {"cycle": 0, "jump": 0, "jump_other": 0}


@pytest.mark.parametrize("n", [3, pytest.param(4, marks=pytest.mark.slow), pytest.param(5, marks=pytest.mark.slow)])
def test_polyomino_counts_and_controllable_subset(n):
    cert = certify(configurations=[], max_boats=n, polyomino_sweep=COARSE, tol=1e-4, precision=1e-2,
                   transition="synchronized")
    conf = cert.configurations
    assert {int(k): v for k, v in conf["by_size"].items()} == {k: FIXED_POLYOMINOES[k] for k in range(1, n + 1)}
    # one-column polyominoes: exactly one per size (the straight column)
    assert conf["one_column"] == n
    assert conf["certified"] == sum(FIXED_POLYOMINOES[k] for k in range(1, n + 1)) - n
    assert cert.verdict == "safe"


def test_invalid_inputs_raise():
    from modboat_verify.errors import DesignError, LatticeError

    with pytest.raises(DesignError, match="gammas"):
        certify(gammas=[1.0, -2.0], configurations=[])
    with pytest.raises(ValueError, match="transition"):
        certify(transition="maybe", configurations=[])
    with pytest.raises(ValueError, match="max_boats"):
        certify(max_boats=0, configurations=[])
    with pytest.raises(LatticeError):
        certify(configurations=["no-such-config"])


# ---------------------------------------------------------------------- CLI
@pytest.mark.slow  # about 8-10 s
def test_cli_exit_1_when_an_obligation_fails(capsys):
    assert main(["certify", "--config", "square", "--gamma", "1", "3.2", "1.07", "--quiet", "--no-hints"]) == 1


def test_cli_strict_exit_1_on_findings(small_cert, monkeypatch, capsys):
    import sys

    certify_module = sys.modules["modboat_verify.proof.certification"]
    # the exit-code logic only: reuse the fixture's certificate (which has findings and holds)
    monkeypatch.setattr(certify_module, "certify", lambda *a, **k: small_cert)
    assert main(["certify", "--quiet"]) == 0
    assert main(["certify", "--strict", "--quiet"]) == 1
    assert "verdict: SAFE" in capsys.readouterr().out


def test_cli_exit_2_for_an_invalid_design_file(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[tail]\nr_t = -1.0\n")
    assert main(["certify", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "r_t" in err[0]
    assert main(["certify", str(tmp_path / "missing.toml"), "--quiet"]) == 2
    with pytest.raises(SystemExit) as exc:  # refused by the option's own check, as argparse does: exit 2
        main(["certify", "--margin-mm", "-3", "--quiet"])
    assert exc.value.code == 2
    assert "--margin-mm '-3' must be a finite length >= 0 (mm)" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_exit_0_json_and_out(tmp_path, capsys):
    assert main(["certify", "--config", "square", "--json", "--quiet", "--out", str(tmp_path),
                 "--transition", "synchronized"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["verdict"] == "safe"
    for name in ("certificate.json", "report.md", "collision-vertical.png", "collision-horizontal.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert "## Obligations" in (tmp_path / "report.md").read_text()


# ---------------------------------------------------------------------- the committed certificate
@pytest.mark.slow  # about 30 s; .ci/run's certificate-diff makes the same comparison
def test_committed_certificate_is_reproduced():
    """Regenerates proofs/certificates/modboat.json: a kernel change that moves a number shows up here.

    Region polygons are compared as sets (Hausdorff distance within
    ``_certdiff.POLYGON_TOL_RAD``), other numbers as before; each difference
    names its obligation and path (tests/_certdiff.py, also behind
    ``.ci/certificate-diff``).
    """
    committed = strip_timings(json.loads(COMMITTED.read_text()))
    fresh = strip_timings(json.loads(certify().to_json()))
    diffs = list(differences(fresh, committed))
    assert not diffs, f"{len(diffs)} differences (fresh vs committed), first: {diffs[:5]}; regenerate with " \
        "`modboat-verify certify --no-hints --out proofs/certificates --name modboat` if the change is intended"


def test_certificate_comparison_names_the_obligation_and_path_and_ignores_vertex_order():
    cert = {"schema": "s", "timings_s": {"H": 1.0},
            "obligations": [{"id": "H", "details": {"regions": [{"region": "r", "lower_bound_m": 0.01,
                                                                 "vertices_rad": [[0, 0], [1, 0], [1, 1]]}]}},
                            {"id": "X", "details": {"regions": [{"region": "s", "lower_bound_m": 0.02,
                                                                 "vertices_rad": [[0, 0], [2, 0], [2, 2], [0, 2]]}]}}]}
    same = json.loads(json.dumps(cert))
    same["timings_s"] = {"H": 9.0}
    # the same square from another start, the other way round, with a repeated and a collinear vertex, 1e-12 off
    same["obligations"][1]["details"]["regions"][0]["vertices_rad"] = [
        [2, 2 + 1e-12], [2, 1], [2, 0], [0, 0], [0, 0], [0, 2]]
    same["obligations"][0]["details"]["regions"][0]["lower_bound_m"] = 0.01 + 1e-12
    assert list(differences(strip_timings(cert), strip_timings(same))) == []
    moved = json.loads(json.dumps(cert))
    moved["obligations"][1]["details"]["regions"][0]["vertices_rad"][2] = [2, 2 + 1e-8]
    moved["obligations"][0]["details"]["regions"][0]["lower_bound_m"] = 0.0101
    diffs = list(differences(moved, cert))
    assert len(diffs) == 2
    assert diffs[0].startswith("obligation H: /obligations[0]/details/regions[0]/lower_bound_m: ")
    assert diffs[1].startswith("obligation X: /obligations[1]/details/regions[0]/vertices_rad: polygons differ by "
                               "1e-08")
    fewer = json.loads(json.dumps(cert))
    del fewer["obligations"][1]["details"]["regions"][0]
    assert list(differences(fewer, cert)) == ["obligation X: /obligations[1]/details/regions: length 0 vs 1"]
