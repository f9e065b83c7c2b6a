"""The examples a new lab runs first (examples/): every one runs and does what its README says.

The runs are slow (certify with its hints, a proxy on loopback, a project's own pytest): they are in
the slow tier, ``python -m pytest -m slow -k examples``; the fast tier checks that the runner runs every
example folder and that the fuzz target is the one the docs describe (tests/test_first_hour.py replays it).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _env():
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"  # this venv's modboat-verify
    env.pop("PYTHONPATH", None)
    return env


def test_the_runner_runs_every_example_folder():
    runner = (EXAMPLES / "run_all.sh").read_text(encoding="utf-8")
    folders = sorted(p.name for p in EXAMPLES.iterdir() if p.is_dir() and not p.name.startswith((".", "_")))
    assert folders == ["first_design", "fuzz_target", "guard_session", "pytest_project"]
    readme = (EXAMPLES / "README.md").read_text(encoding="utf-8")
    for name in folders:
        assert f"run {name} " in runner, f"run_all.sh does not run {name}"
        assert f"[{name}/]({name}/)" in readme, f"examples/README.md does not list {name}"
    for script in EXAMPLES.glob("*/run.sh"):
        assert os.access(script, os.X_OK), f"{script} is not executable"
    assert os.access(EXAMPLES / "run_all.sh", os.X_OK)


@pytest.mark.slow
def test_every_example_runs(tmp_path):
    r = subprocess.run(["bash", str(EXAMPLES / "run_all.sh")], capture_output=True, text=True, env={
        **_env(), "EXAMPLES_OUT": str(tmp_path)}, timeout=900)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-4000:]
    for name in ("fuzz_target", "pytest_project", "guard_session", "first_design"):
        assert f"==== example: {name} passed" in r.stdout
    assert "certified SAFE" in r.stdout and "every answer as expected" in r.stdout


@pytest.mark.slow
def test_the_guard_fixture_under_given_fails_the_health_check_as_the_example_says(tmp_path):
    """What examples/pytest_project's docstring warns of: modboat_guard under @given is refused."""
    project = tmp_path / "project"
    shutil.copytree(EXAMPLES / "pytest_project", project)
    (project / "tests" / "test_wrong_way.py").write_text(
        "from hypothesis import given, strategies as st\n\n"
        "@given(st.floats(0.0, 1.0))\n"
        "def test_shares_one_guard(modboat_guard, amplitude):\n"
        "    pass\n", encoding="utf-8")
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_wrong_way.py"],
                       cwd=project, capture_output=True, text=True, env=_env(), timeout=300)
    assert r.returncode == 1 and "function_scoped_fixture" in r.stdout, r.stdout[-3000:]
