"""False "pass" and "VERIFIED" answers, each reproduced and each refused.

Every test here starts from a way the suite once answered "safe" (or
"VERIFIED") for something that is not: a tampered certificate, an edited
audit log, a design file read with other defaults, a checker sharing its
process with what it checks.  The judge is never the code under test: the
expected answer is the tamper's (it must fail), and geometry is judged by
shapely on dense outlines.
"""

from __future__ import annotations

import copy
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from modboat_verify import Guard, Lattice, TailDesign
from modboat_verify.independent.check_audit import check_audit
from modboat_verify.independent.check_design import (
    PAPER_SECTIONS,
    compare_sections,
    motor_model_source,
    normalise_sections,
    sections_from_file,
    sections_hash,
)
from modboat_verify.independent.check_outline import own_outline
from modboat_verify.independent.check_proof import b_brackets, read_design, required_regions
from modboat_verify.independent.check_statements import check_statements

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "proofs" / "certificates" / "modboat.json"
DESIGN = ROOT / "modboat_verify" / "data" / "modboat.toml"
#: modules the checker's process must never hold (what it checks)
FORBIDDEN = ("modboat_verify.kernel", "modboat_verify.proof", "modboat_verify.runtime", "modboat_verify.model",
             "modboat_verify.design_tools", "modboat_verify.commands", "modboat_verify.testing",
             "modboat_verify.sim", "modboat_verify.identification", "numba")


# ---------------------------------------------------------------------- the checker's process
_PROBE = """
import json, sys
from modboat_verify.cli import main
rc = main(sys.argv[1:])
mods = sorted(m for m in sys.modules if m.startswith("modboat_verify") or m.split(".")[0] in ("numba", "llvmlite"))
print("\\nMODULES " + json.dumps({"rc": rc, "modules": mods}))
"""


def _probe(*args, cwd=None):
    out = subprocess.run([sys.executable, "-c", _PROBE, *map(str, args)], capture_output=True, text=True,
                         timeout=600, cwd=cwd)
    line = [x for x in out.stdout.splitlines() if x.startswith("MODULES ")]
    assert line, out.stdout + out.stderr
    return json.loads(line[-1][len("MODULES "):]), out


def _assert_lean(mods):
    bad = [m for m in mods if m.startswith(FORBIDDEN) or m.split(".")[0] in ("numba", "llvmlite")]
    assert not bad, f"the checker's process loaded {bad}"
    allowed = {"modboat_verify", "modboat_verify._version", "modboat_verify.errors", "modboat_verify.cli"}
    assert all(m in allowed or m.startswith("modboat_verify.independent") for m in mods), mods


def test_check_proof_on_a_tampered_certificate_loads_only_the_checker(tmp_path):
    """Catches: the command line importing command modules (and through them numba and the kernels) first.

    The certificate's design is tampered so the check ends early (fast), but it
    runs the whole command path: parse, read, hash, fail, print.
    """
    cert = json.loads(COMMITTED.read_text())
    cert["design"]["tail"]["r_p"] *= 1.3
    (tmp_path / "t.json").write_text(json.dumps(cert))
    (tmp_path / "t.proof.npz").write_bytes(b"not a zip")  # an unreadable proof: exit 2
    res, out = _probe("check-proof", tmp_path / "t.json")
    assert res["rc"] == 2, out.stderr
    _assert_lean(res["modules"])


def test_audit_check_loads_only_the_checker(audit_session):
    """Catches: ``audit --check`` building the full command line (the guard, the kernels) before it checks."""
    res, out = _probe("audit", audit_session, "--check")
    assert res["rc"] == 0, out.stdout + out.stderr
    _assert_lean(res["modules"])
    assert "modboat_verify.independent.check_audit" in res["modules"]


@pytest.mark.slow
def test_check_proof_of_the_committed_certificate_runs_with_the_checker_alone():
    """The whole check of the committed certificate, in a process that loads nothing it checks."""
    res, out = _probe("check-proof", COMMITTED, "--design", DESIGN)
    _assert_lean(res["modules"])
    assert res["rc"] == 0, out.stdout + out.stderr


_LEAN_PROBE = """
import json, os, runpy, sys, sysconfig
before = set(sys.modules)  # what the interpreter loaded at start-up (site, .pth hooks)
sys.argv = ["modboat_verify.independent", *sys.argv[1:]]
try:
    runpy.run_module("modboat_verify.independent", run_name="__main__", alter_sys=True)
except SystemExit as exc:
    rc = exc.code
paths = sysconfig.get_paths()
site = paths["purelib"]
roots = [paths["stdlib"], paths["platstdlib"], os.environ["PYTHONPATH"] + "/modboat_verify"]
roots += [os.path.join(site, p) for p in ("numpy", "shapely", "numpy.libs", "shapely.libs")]
foreign = sorted(m for m, mod in list(sys.modules.items()) if m not in before
                 and getattr(mod, "__file__", None) and not any(os.path.realpath(mod.__file__).startswith(
                     os.path.realpath(r) + os.sep) for r in roots))
ours = sorted(m for m in sys.modules if m.startswith("modboat_verify"))
print("\\nMODULES " + json.dumps({"rc": rc, "foreign": foreign, "modules": ours}))
"""


@pytest.mark.slow
def test_the_committed_certificate_checks_in_a_venv_with_only_numpy_and_shapely(tmp_path):
    """The lean run (docs/proofcheck.md): a fresh venv of the base interpreter with numpy and shapely from the index,
    the checkout on PYTHONPATH, no install of the package: VERIFIED, exit 0; numba is not even importable there.

    Catches: the checker (or the root package's import) needing anything but numpy, shapely and the standard
    library.
    """
    import numpy
    import shapely

    venv = tmp_path / "lean"
    subprocess.run([sys._base_executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    pip = subprocess.run([str(py), "-m", "pip", "install", "-q", f"numpy=={numpy.__version__}",
                          f"shapely=={shapely.__version__}"], capture_output=True, text=True, timeout=900)
    if pip.returncode:
        pytest.skip(f"pip could not install numpy and shapely into a fresh venv: {pip.stderr[-400:]}")
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT), "HOME": str(tmp_path), "PYTHONNOUSERSITE": "1"}
    no_numba = subprocess.run([str(py), "-c", "import numba"], capture_output=True, text=True, env=env, timeout=120)
    assert no_numba.returncode != 0 and "No module named 'numba'" in no_numba.stderr
    listed = subprocess.run([str(py), "-m", "pip", "list", "--format=json"], capture_output=True, text=True,
                            env={**env, "PYTHONPATH": ""}, timeout=120)  # what the venv holds, not the checkout
    names = {p["name"].lower() for p in json.loads(listed.stdout)}
    assert names <= {"numpy", "shapely", "pip", "setuptools", "wheel"}, names
    out = subprocess.run([str(py), "-c", _LEAN_PROBE, "check-proof", str(COMMITTED), "--design", str(DESIGN)],
                         capture_output=True, text=True, env=env, timeout=1800, cwd=tmp_path)
    line = [x for x in out.stdout.splitlines() if x.startswith("MODULES ")]
    assert line, out.stdout + out.stderr
    res = json.loads(line[-1][len("MODULES "):])
    assert res["rc"] == 0 and out.stdout.startswith("check-proof: VERIFIED"), out.stdout + out.stderr
    assert res["foreign"] == [], res["foreign"]  # every module loaded: stdlib, numpy, shapely or the checkout's
    _assert_lean(res["modules"])


def test_python_m_entry_runs_the_checker(tmp_path):
    """``python -m modboat_verify.independent`` is the documented entry: same answers, exit codes and errors."""
    out = subprocess.run([sys.executable, "-m", "modboat_verify.independent", "check-proof",
                          str(tmp_path / "missing.json")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "does not exist" in out.stderr
    out = subprocess.run([sys.executable, "-m", "modboat_verify.independent", "audit", str(tmp_path / "x")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "--check" in out.stderr


def test_checker_modules_are_the_stated_trusted_base():
    """The trusted base in docs/proofcheck.md names every module of the checker, and nothing else of the package."""
    doc = (ROOT / "docs" / "proofcheck.md").read_text()
    mods = sorted(p.name for p in (ROOT / "modboat_verify" / "independent").glob("*.py"))
    for m in mods:
        assert f"`{m}`" in doc, f"docs/proofcheck.md does not list independent/{m} in the trusted base"


# ---------------------------------------------------------------------- design files and hashes
MINIMAL = {
    "r_p only": "[tail]\nr_p = 0.015\n",
    "empty": "",
    "tent and motors": "[tail]\nr_t = 0.08\nr_p = 0.012\ntheta_w = 0.7\n[motors]\nmodel = 'synchronized'\n",
    "knots": "[tail]\nprofile = 'piecewise-linear'\nknots = [[-3.141592653589793, 0.07], [0, 0.09], "
             "[3.141592653589793, 0.07]]\n[waveform]\namplitude_max_rad = 2\n",
    "equal speed": "[motors]\nmodel = 'equal-speed'\nslew_rate_rad_per_s = 6\n[wake]\nalpha = [1, 0.8]\n",
}


@pytest.mark.parametrize("name", sorted(MINIMAL))
def test_the_checker_reads_a_design_file_as_the_package_does(name, tmp_path):
    """Catches: the checker's defaults drifting from TailDesign.from_toml's (a minimal file was an input error)."""
    f = tmp_path / "d.toml"
    f.write_text(MINIMAL[name])
    mine = sections_from_file(f)
    theirs = TailDesign.from_toml(f)
    assert sections_hash(mine) == theirs.content_hash()
    assert compare_sections(mine, normalise_sections(theirs.to_sections(), fill=False), "x") == []


def test_the_checkers_paper_values_are_the_packages():
    """Catches: an edit of the paper's values in one copy only."""
    motors = TailDesign.modboat().to_sections()["motors"]  # the paper's design file declares its motors
    assert sections_hash({**PAPER_SECTIONS, "motors": motors}) == TailDesign.modboat().content_hash()


def test_motor_model_source_is_derived_from_the_design():
    s = normalise_sections(TailDesign.modboat().to_sections(), fill=False)
    assert motor_model_source(s, "phase-locked") == "declared"
    assert motor_model_source(s, "independent") == "given"
    assert motor_model_source(s, "synchronized") == "given"
    s.pop("motors")
    assert motor_model_source(s, "independent") == "assumed"
    assert motor_model_source(s, "equal-speed") == "given"


def test_design_comparison_names_the_motor_model(tmp_path):
    f = tmp_path / "d.toml"
    f.write_text("[motors]\nmodel = 'synchronized'\n")
    cert = normalise_sections(TailDesign.modboat().to_sections(), fill=False)
    diff = compare_sections(sections_from_file(f), cert, "design")
    assert any("[motors] model" in p for p in diff), diff


# ---------------------------------------------------------------------- the certificate's statements
@pytest.fixture(scope="module")
def committed():
    return json.loads(COMMITTED.read_text())


def _statements(cert):
    """check_statements on a certificate, with the leaves' part taken as verified (the leaves are not the point)."""
    raw = {k: v for k, v in cert["design"].items() if k not in ("name", "sha256")}
    d = read_design(raw)
    need = required_regions(d, cert["transition"], cert["margin_m"], b_brackets(cert))
    summary = {}
    for o in cert["obligations"]:
        if o.get("holds") and o["id"] in ("H", "V", "B", "X", "R"):
            summary[o["id"]] = {"status": "verified", "least_bound_m": 0.0, "lowest": []}
        elif o["id"] == "D":
            summary["D"] = {"status": "bound"}
    return check_statements(cert, d, summary, need, cert["margin_m"], cert["transition"],
                            cert["rigour"]["kernel_error_m"], own_outline(d.knots, n=1024), d.r_max)


def _ob(cert, oid):
    return next(o for o in cert["obligations"] if o["id"] == oid)


def test_the_committed_certificates_statements_hold(committed):
    problems, rows = _statements(committed)
    assert problems == [], problems
    status = {r["statement"]: r["status"] for r in rows}
    assert status["verdict"] == "re-derived" and status["K holds"] == "re-derived"
    assert status["A holds"] == "not checked"


def test_a_verdict_set_to_safe_fails(committed):
    cert = copy.deepcopy(committed)
    next(o for o in cert["obligations"] if o["id"] == "H")["holds"] = False  # H fails, yet the verdict says safe
    cert["verdict"] = "safe"
    problems, _ = _statements(cert)
    assert any("does not follow from the obligations" in p for p in problems), problems


def test_a_deleted_obligation_fails(committed):
    cert = copy.deepcopy(committed)
    cert["obligations"] = [o for o in cert["obligations"] if o["id"] != "X"]
    cert["verdict"] = "safe"
    problems, _ = _statements(cert)
    assert any("obligation X is stated 0 times" in p for p in problems), problems


def test_a_raised_least_clearance_fails(committed):
    """H's least clearance set to 30 mm: above what the certificate itself found, and above the checker's own."""
    cert = copy.deepcopy(committed)
    _ob(cert, "H")["min_clearance_m"] = 0.030
    problems, _ = _statements(cert)
    assert any(p.startswith("H: the stated least clearance 30.000000 mm is above") for p in problems), problems
    # the same with least_found and the witness's clearance raised too: the checker's clearance at the witness
    _ob(cert, "H")["least_found_m"] = 0.031
    _ob(cert, "H")["witness"]["clearance_m"] = 0.031
    problems, _ = _statements(cert)
    assert any("at the stated witness" in p for p in problems), problems


def test_a_raised_gamma_max_fails(committed):
    cert = copy.deepcopy(committed)
    cert["gamma_max"]["capped"] = 3.5
    problems, _ = _statements(cert)
    assert any(p.startswith("gamma_max.capped=3.5 is not the safe end") for p in problems), problems


def test_a_changed_k_table_verdict_fails(committed):
    cert = copy.deepcopy(committed)
    _ob(cert, "K")["holds"] = True
    problems, _ = _statements(cert)
    assert any(p.startswith("K: the certificate says holds=True") for p in problems), problems


def test_a_margin_edited_in_one_obligation_fails(committed):
    cert = copy.deepcopy(committed)
    _ob(cert, "V")["bound"]["margin_m"] = 0.002
    problems, _ = _statements(cert)
    assert any("its margin 0.002 m" in p for p in problems), problems


# ---------------------------------------------------------------------- end to end on the committed proof
def _copy_committed(tmp_path, change):
    cert = json.loads(COMMITTED.read_text())
    change(cert)
    dst = tmp_path / "c.json"
    dst.write_text(json.dumps(cert))
    shutil.copy(COMMITTED.with_name("modboat.proof.npz"), tmp_path / "c.proof.npz")
    return dst


@pytest.mark.slow
def test_check_proof_refuses_each_tamper_of_the_committed_certificate(tmp_path):
    """The issue's rows 3 to 6 end to end: each tamper alone turns VERIFIED into FAILED."""
    from modboat_verify.independent.check_proof import check_proof

    def verdict(c):
        c["verdict"] = "unsafe" if c["verdict"] == "safe" else "safe"  # the other verdict, whichever it is

    def design(c):
        c["design"]["tail"]["r_p"] *= 1.1  # (x 1.3 is no valid tent: an input error that names the hash too)

    def source(c):
        c["transition"] = "synchronized"  # what certify --transition synchronized writes for this design
        c["transition_source"] = "declared"

    for change, words in ((verdict, "does not follow"), (design, "hash to"), (source, "motor model")):
        res = check_proof(_copy_committed(tmp_path, change), workers=2)
        assert not res.verified and any(words in p for p in res.problems), (change.__name__, res.problems)
    from modboat_verify.errors import ProofError

    with pytest.raises(ProofError, match="hash to"):
        check_proof(_copy_committed(tmp_path, lambda c: c["design"]["tail"].update(r_p=0.015 * 1.3)), workers=2)
    minimal = tmp_path / "minimal.toml"
    minimal.write_text("[tail]\nr_p = 0.015\n")  # the paper's design, but no [motors]: it declares none
    res = check_proof(COMMITTED, design_file=minimal, workers=2)
    assert not res.verified and any("[motors]" in p for p in res.problems), res.problems
    assert check_proof(COMMITTED, design_file=DESIGN, workers=2).verified


# ---------------------------------------------------------------------- audit --check
@pytest.fixture(scope="module")
def audit_session(tmp_path_factory):
    path = tmp_path_factory.mktemp("audit") / "session.jsonl"
    lat = Lattice.from_file("L")
    g = Guard(lat, audit_log=str(path), proofs=True, transition="independent")
    rng = np.random.default_rng(3)
    for _ in range(6):
        cmd = {"period_s": 1.5, "boats": [{"id": i, "phi0": float(rng.choice([0.0, math.pi])),
                                           "amplitude": float(rng.uniform(0.0, 2.5))} for i in lat.ids]}
        g.check(cmd)
    g.close()
    return path


def _records(path):
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _write(path, recs):
    path.write_text("".join(json.dumps(r) + "\n" for r in recs))


def test_an_edited_stop_that_releases_a_contact_fails_the_audit(audit_session, tmp_path):
    """A decision edited to 'rejected' releasing (0, 2.5), (pi, 2.5) on a column, reasons emptied: not VERIFIED."""
    recs = _records(audit_session)
    dec = [r for r in recs if r.get("type") == "decision"]
    r = dec[-1]
    r["verdict"] = "rejected"
    r["reasons"] = []
    r["released"] = {"period_s": 1.5, "boats": [{"id": i, "phi0": math.pi if i == 2 else 0.0,
                                                 "amplitude": 2.5 if i in (1, 2) else 0.0} for i in range(1, 6)]}
    bad = tmp_path / "stop.jsonl"
    _write(bad, recs)
    res = check_audit(bad)
    assert not res.verified, res.summary()
    assert any("cannot prove it safe" in p and "vertical pair (1, 2)" in p for p in res.problems), res.problems


def test_a_stop_without_its_proof_is_proven_by_the_checker(audit_session, tmp_path):
    """A real safe stop whose leaves are gone is re-proven by the checker's own search, not taken on trust."""
    recs = _records(audit_session)
    stops = [r for r in recs if r.get("type") == "decision" and r["verdict"] == "rejected"]
    assert stops
    for r in stops:
        r.pop("proof", None)
    bad = tmp_path / "bare.jsonl"
    _write(bad, recs)
    res = check_audit(bad)
    assert res.verified, res.problems
    assert res.proven_by_checker == len(stops)


# ---------------------------------------------------------------------- every pair within reach
def _spike_design(base=0.06, spike=0.175, width=0.01):
    """A piecewise-linear tail with one thin spike at atan2(1, 2) + pi/2: it points along a knight's move."""
    d0 = math.atan2(1, 2) + math.pi / 2
    knots = [[-math.pi, base], [d0 - width, base], [d0, spike], [d0 + width, base], [math.pi, base]]
    return TailDesign.from_dict({"tail": {"profile": "piecewise-linear", "r_t": 0.0762, "knots": knots}})


def _dense_outline(design, phi, centre, n=20000):
    """The true outline, densely sampled (shapely polygon): r(delta) linear between knots, tip at phi - pi/2."""
    d = np.array([k[0] for k in design.knots] + [design.knots[0][0] + 2 * math.pi])
    r = np.array([k[1] for k in design.knots] + [design.knots[0][1]])
    delta = np.linspace(-math.pi, math.pi, n, endpoint=False)
    # every knot exactly, so the spike's tip is not cut
    delta = np.unique(np.r_[delta, [k[0] for k in design.knots if k[0] < math.pi]])
    rr = np.interp(d[0] + np.mod(delta - d[0], 2 * math.pi), d, r)
    th = delta + phi - math.pi / 2
    import shapely

    return shapely.Polygon(np.c_[centre[0] + rr * np.cos(th), centre[1] + rr * np.sin(th)])


def test_a_knight_move_spike_that_overlaps_is_not_passed():
    """The issue's row 1: lattice ..#/###, boat 1 phi0 = pi, the rest 0, amplitudes 0: boats 1 and 2 overlap.

    Judged by shapely on the dense outlines; the guard checked only the four neighbour kinds and passed.
    """
    design = _spike_design()
    lat = Lattice.from_ascii("..#\n###", design=design)
    centres = {b: (float(lat.x[lat.index_of(b)]), float(lat.y[lat.index_of(b)])) for b in lat.ids}
    phi0 = {b: math.pi if b == 1 else 0.0 for b in lat.ids}
    polys = {b: _dense_outline(design, phi0[b], centres[b]) for b in lat.ids}
    assert polys[1].intersection(polys[2]).area > 1e-7  # m^2: they overlap
    touching = {(a, b) for a in lat.ids for b in lat.ids if a < b and polys[a].intersects(polys[b])}
    assert touching == {(1, 2)}  # and nothing else touches: only the knight's-move pair can catch it
    g = Guard(lat, design, cell_rad=None, field_n=None)
    assert ("offset(-2,-1)", 1, 2) in g.pairs
    d = g.check({"period_s": 1.5, "boats": [{"id": b, "phi0": phi0[b], "amplitude": 0.0} for b in lat.ids]})
    assert d.verdict != "pass"
    assert any("offset(-2,-1) pair (1, 2)" in r for r in d.reasons), d.reasons


@pytest.mark.parametrize("cells,reach", [("..#\n###", 0.35), ("###\n###\n###", 0.47), ("#..#\n####", 0.3),
                                          ("##\n##", 0.2), ("#\n#\n#\n#", 0.31)])
def test_pairs_within_are_every_pair_closer_than_the_reach(cells, reach):
    """Catches: a pair within reach left out, or a kind named with the wrong offset (judged by brute force)."""
    lat = Lattice.from_ascii(cells)
    assert set(lat.pairs()) <= set(lat.pairs_within(reach))
    xy = {b: np.array([lat.x[lat.index_of(b)], lat.y[lat.index_of(b)]]) for b in lat.ids}
    # every pair within reach, and the neighbours (touching cells, diagonals included) always
    want = {frozenset((a, b)) for a in lat.ids for b in lat.ids
            if a != b and (float(np.hypot(*(xy[a] - xy[b]))) < reach
                           or float(np.abs(xy[a] - xy[b]).max()) < 1.5 * lat.pitch)}
    got = lat.pairs_within(reach)
    assert {frozenset((a, b)) for _, a, b in got} == want
    assert len(got) == len(want)
    from modboat_verify.kernel.clearance import pair_offset

    for kind, a, b in got:  # the kind's offset is where the second boat is
        np.testing.assert_allclose(pair_offset(None, kind), xy[b] - xy[a], atol=1e-12)


def test_the_checker_and_the_certifier_agree_on_the_far_kinds():
    """The checker's own enumeration of kinds its disc bound does not settle is the certifier's (several tails)."""
    from modboat_verify.kernel.checker import reach_kinds

    for spike in (0.09, 0.15, 0.1524, 0.175, 0.3):
        design = _spike_design(spike=spike)
        d = read_design(design.to_sections())
        for margin in (0.0, 0.004):
            mine = {k for k, b in reach_kinds(design, margin=margin).items() if not b > margin}
            assert set(d.far_kinds(margin)) == mine, (spike, margin)
            regions = required_regions(d, "independent", margin)["D"]
            diag = set() if 2 * math.sqrt(2) * design.r_t - 2 * design.r_max > margin else {"diagonal-right",
                                                                                            "diagonal-left"}
            assert {k for k, _, _ in regions} == mine | diag
            assert bool(mine) == (spike >= 0.1524)  # a spike of half the pitch reaches two cells: bound 0


def test_the_audit_rebuilds_the_far_pairs_the_guard_checks():
    from modboat_verify.independent.check_audit import pairs_from_ascii

    design = _spike_design()
    lat = Lattice.from_ascii("#..#\n####\n#..#", design=design)
    g = Guard(lat, design, cell_rad=None, field_n=None)
    assert pairs_from_ascii(lat.to_ascii(), read_design(design.to_sections())) == set(g.pairs)


@pytest.mark.slow
def test_certify_checks_the_knight_move_pair_and_finds_its_contact():
    """Certify's D covers the farther kinds: the knight's-move pair fails with a witness shapely confirms."""
    from modboat_verify.kernel.clearance import pair_offset
    from modboat_verify.proof.obligations import obligation_d

    design = _spike_design()
    r = obligation_d(design, tol=1e-4)
    assert not r.holds
    rows = {k["pair"]: k for k in r.details["kinds"]}
    assert {"offset(-2,-1)", "offset(+2,-1)", "offset(+2,+0)", "offset(+0,-2)"} <= set(rows)
    w = rows["offset(-2,-1)"]
    assert w["status"] == "unsafe"
    a = _dense_outline(design, w["witness_rad"][0], (0.0, 0.0))
    b = _dense_outline(design, w["witness_rad"][1], pair_offset(design, "offset(-2,-1)"))
    assert a.distance(b) <= 1e-6  # m: they touch there (judged on the dense true outlines)
