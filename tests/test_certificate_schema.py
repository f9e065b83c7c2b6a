"""The certificate's machine-readable JSON Schema: shipped, equal to the documented copy, and it has teeth."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

jsonschema = pytest.importorskip("jsonschema")

from modboat_verify import certificate_schema, certify  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "proofs" / "certificates" / "modboat.json"


@pytest.fixture(scope="module")
def validator():
    schema = certificate_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_the_packaged_schema_is_the_documented_one():
    assert certificate_schema() == json.loads((ROOT / "proofs" / "certificate.schema.json").read_text("utf-8"))


def test_the_committed_certificate_validates(validator):
    errors = sorted(validator.iter_errors(json.loads(COMMITTED.read_text("utf-8"))), key=str)
    assert not errors, "\n".join(f"{list(e.path)}: {e.message}" for e in errors[:10])


@pytest.mark.slow
def test_a_fresh_certificate_validates(validator):
    cert = certify(configurations=["L"])
    d = json.loads(cert.to_json())  # through the JSON text, as a reader gets it
    errors = sorted(validator.iter_errors(d), key=str)
    assert not errors, "\n".join(f"{list(e.path)}: {e.message}" for e in errors[:10])


@pytest.mark.slow
def test_a_certificate_with_hints_validates(validator):
    """A failing design (gamma(2) = 3.2 breaks V) with its hints: the margin hint and a short search."""
    cert = certify(configurations=["square"], gammas=[1.0, 3.2, 1.07], transition="synchronized", hints=True,
                   hint_seconds=5.0)
    d = json.loads(cert.to_json())
    assert d["hints"] and any(h["parameter"] == "margin" for h in d["hints"])
    errors = sorted(validator.iter_errors(d), key=str)
    assert not errors, "\n".join(f"{list(e.path)}: {e.message}" for e in errors[:10])
    for bad in ({"obligation": "V", "parameter": "gamma(2)"}, {"obligation": "Q", "parameter": "x", "message": "m"},
                {"obligation": "V", "parameter": "r_p", "message": "m", "direction": "<"}):
        assert not validator.is_valid({**d, "hints": [bad]})


def _drop(d, *path):
    for k in path[:-1]:
        d = d[k]
    del d[path[-1]]


@pytest.mark.parametrize(
    "break_it",
    [
        lambda d: _drop(d, "verdict"),
        lambda d: d.update(verdict="probably"),
        lambda d: d.update(schema="modboat-verify.certificate/2"),
        lambda d: d.update(margin_m=-0.001),
        lambda d: d["obligations"].reverse(),
        lambda d: d["obligations"].pop(),
        lambda d: _drop(d, "obligations", 0, "holds"),
        lambda d: d["obligations"][0].update(holds="yes"),
        lambda d: d["obligations"][1].update(min_clearance_m="NaN"),
        lambda d: d["findings"].append({"id": "H"}),
        lambda d: d["design"].update(sha256="not-a-hash"),
        lambda d: d["rigour"].update(lipschitz_m_per_rad=0.0),
        lambda d: d["configurations"]["by_size"].update(zero=1),
        lambda d: d["gamma_max"].update(uncapped=0.5),
    ],
)
def test_a_broken_certificate_does_not_validate(validator, break_it):
    """Catches a schema so loose that a certificate missing its verdict, or with obligations out of order, passes."""
    d = json.loads(COMMITTED.read_text("utf-8"))
    bad = copy.deepcopy(d)
    break_it(bad)
    assert not validator.is_valid(bad)
