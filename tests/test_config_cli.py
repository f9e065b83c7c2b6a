"""``modboat-verify config``: output with units, JSON, and exit codes."""

from __future__ import annotations

import json
import re

import pytest

from modboat_verify.cli import main


def _run(capsys, *argv):
    rc = main(["config", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_text_output_carries_units(capsys):
    rc, out, err = _run(capsys, "L", "--wrench", "0.05", "0.002")
    assert rc == 0 and err == ""
    assert "3.300 kg" in out and "126.750 g m^2" in out and "152.4 mm" in out
    assert "4.67 kg/m at width 2 boats" in out and "107 g m^2 at width 4 boats" in out
    assert "columns (front to rear): [1 2 3 4]  [5]" in out
    assert "force mN" in out and "amplitude rad" in out
    assert "EXTRAPOLATED" not in out


def test_extrapolation_flag_printed(capsys, tmp_path):
    rc, out, _ = _run(capsys, "parallel-5")
    assert rc == 0 and "EXTRAPOLATED" not in out
    p = tmp_path / "seven.txt"
    p.write_text("#######\n")
    rc, out, _ = _run(capsys, str(p))
    assert rc == 0 and out.count("EXTRAPOLATED") == 2
    rc, out, _ = _run(capsys, str(p), "--json")
    d = json.loads(out)
    assert d["drag"]["extrapolated"] is True and d["drag"]["c_l_extrapolated"] is True


def test_json_output(capsys):
    rc, out, _ = _run(capsys, "P", "--json", "--wrench", "0.03", "-0.001")
    assert rc == 0
    d = json.loads(out)
    assert d["n_boats"] == 5 and d["mass_kg"] == pytest.approx(3.3)
    assert [b["k"] for b in d["boats"]] == [1, 1, 2, 2, 3]
    forces = [b["force_n"] for b in d["allocation"]["boats"]]
    assert sum(forces) == pytest.approx(0.03)
    assert d["boats"][1]["gamma_from_alpha"] == 1.0 and d["boats"][2]["gamma_table"] == 1.49


@pytest.mark.parametrize(
    "argv, match",
    [
        (["no-such-config"], "neither a file nor an embedded name"),
        (["parallel-3", "--wrench", "nan", "0"], "surge force=nan must be finite"),
        (["parallel-3", "--design", "/no/such/design.toml"], "cannot be read"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, match):
    rc, out, err = _run(capsys, *argv)
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and re.search(match, err)


def test_one_column_prints_but_refuses_allocation(capsys, tmp_path):
    p = tmp_path / "col.txt"
    p.write_text("#\n#\n#\n")
    rc, out, _ = _run(capsys, str(p))
    assert rc == 0 and "controllable    no" in out
    rc, out, err = _run(capsys, str(p), "--wrench", "1", "0")
    assert rc == 2 and "one column wide" in err


def test_bad_lattice_file_exits_2(capsys, tmp_path):
    p = tmp_path / "bad.txt"
    p.write_text("#.\n.#\n")
    rc, _, err = _run(capsys, str(p))
    assert rc == 2 and "not 4-connected" in err


def test_argparse_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["config", "L", "--wrench", "1"])
    assert exc.value.code == 2
