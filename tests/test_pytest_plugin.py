"""The pytest plugin, in a fresh project that installs modboat-verify from its path.

A new virtual environment, made from the base interpreter without its
site-packages, gets ``pip install -e "<this checkout>[test]"`` from the
package index, as an outside project would install it; a check then asserts
that every third-party package it imports lives inside that environment, so
the tests pass only where the project's own metadata brings what it needs.  A
pytester project then runs pytest with that environment's Python, without
PYTHONPATH, so the plugin can only come in through the ``pytest11`` entry
point of the installed metadata.  These tests install from the index and sit
in the slow tier (``-m slow``).  Catches a missing or misspelt entry point, fixtures that
do not build, profiles that are not registered with Hypothesis, a ``slow``
marker that ``-m slow`` cannot select, and type strategies that draw invalid
values.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

USER_TESTS = textwrap.dedent(
    '''
    import math

    import pytest
    from hypothesis import given, settings, strategies as st

    from modboat_verify import CycleCommand, Guard, Lattice, TailDesign


    def test_fixtures(modboat_design, modboat_lattice, modboat_guard, modboat_warmup):
        assert modboat_design.name and modboat_lattice.n == 5 and isinstance(modboat_guard, Guard)
        assert modboat_warmup >= 0.0
        cmd = {"period_s": 1.5, "boats": [{"id": i, "phi0": 0.0, "amplitude": 1.0} for i in modboat_lattice.ids]}
        assert modboat_guard.check(cmd).verdict == "pass"


    def test_profile_from_the_command_line():
        from modboat_verify.testing.pytest_plugin import PROFILES

        assert settings.get_current_profile_name() == "modboat-ci"
        assert settings.default.max_examples == PROFILES["modboat-ci"]["max_examples"]


    @settings(max_examples=25, deadline=None)
    @given(st.from_type(TailDesign), st.from_type(Lattice), st.from_type(CycleCommand))
    def test_types_draw_valid_values(design, lattice, command):
        assert design.r_min > 0 and math.isfinite(design.r_max)
        assert isinstance(lattice, Lattice) and lattice.n >= 1
        assert isinstance(command, CycleCommand) and command.boats


    @pytest.mark.slow
    def test_marked_slow():
        pass
    '''
)


#: what the inner environment must import from its own site-packages, never from outside
THIRD_PARTY = ("numpy", "numba", "scipy", "shapely", "matplotlib", "tqdm", "hypothesis", "pytest")

ISOLATION_CHECK = textwrap.dedent(
    """
    import importlib, json, sys
    outside = {}
    for name in sys.argv[1:]:
        mod = importlib.import_module(name)
        if not mod.__file__.startswith(sys.prefix):
            outside[name] = mod.__file__
    print(json.dumps({"prefix": sys.prefix, "base_prefix": sys.base_prefix, "outside": outside}))
    """
)


def _clean_env() -> dict[str, str]:
    """The caller's environment less what would let the inner one see outside packages."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["PYTHONNOUSERSITE"] = "1"
    return env


def _pip_install(python: Path) -> None:
    cmd = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check", "-e", f"{ROOT}[test]"]
    last = subprocess.run(cmd, capture_output=True, text=True, env=_clean_env(), timeout=1200)
    if last.returncode != 0:
        pytest.fail(f"pip install -e {ROOT}[test] into a fresh venv failed:\n{last.stdout}\n{last.stderr}")


@pytest.fixture(scope="module")
def venv_python(tmp_path_factory) -> Path:
    venv = tmp_path_factory.mktemp("venv")
    # sys._base_executable is the interpreter a venv was made from (sys.executable inside a venv is the venv's)
    base = getattr(sys, "_base_executable", None) or sys.executable
    subprocess.run([base, "-m", "venv", str(venv)], check=True, timeout=300, env=_clean_env())
    python = venv / "bin" / "python"
    _pip_install(python)
    return python


@pytest.mark.slow
def test_the_inner_environment_imports_nothing_from_outside(venv_python):
    """Catches a venv that borrows the base interpreter's packages: a green run that a new machine turns red."""
    import json

    proc = subprocess.run([str(venv_python), "-c", ISOLATION_CHECK, *THIRD_PARTY, "modboat_verify"],
                          capture_output=True, text=True, env=_clean_env(), timeout=300)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    outside = {k: v for k, v in info["outside"].items() if k != "modboat_verify"}
    assert outside == {}, f"imported from outside {info['prefix']}: {outside}"
    # the editable install points at this checkout, and nowhere else
    assert info["outside"].get("modboat_verify", "").startswith(str(ROOT)), info


def _run(pytester, python, *args):
    env = {k: v for k, v in _clean_env().items() if k not in ("MODBOAT_HYPOTHESIS_PROFILE", "CI")}
    proc = subprocess.run([str(python), "-m", "pytest", "-p", "no:cacheprovider", "-rs", *args],
                          cwd=pytester.path, capture_output=True, text=True, env=env, timeout=900)
    return proc


@pytest.mark.slow
def test_the_plugin_comes_through_the_entry_point(pytester, venv_python):
    pytester.makepyfile(test_user=USER_TESTS)
    proc = _run(pytester, venv_python, "--hypothesis-profile=modboat-ci")
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "3 passed, 1 skipped" in out, out
    assert "modboat-verify: hypothesis profile 'modboat-ci'" in out, out
    assert "select with -m slow" in out, out

    proc = _run(pytester, venv_python, "--hypothesis-profile=modboat-ci", "-m", "slow")
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0 and "1 passed, 3 deselected" in out, out

    # Disabled by its entry-point name, the fixtures are gone: proof that the entry point brought them.
    proc = _run(pytester, venv_python, "-p", "no:modboat_verify", "-k", "fixtures")
    assert proc.returncode != 0 and "fixture 'modboat_design' not found" in proc.stdout, proc.stdout


@pytest.mark.slow
def test_the_nightly_profile_runs_slow_tests(pytester, venv_python):
    pytester.makepyfile(test_user=USER_TESTS)
    proc = _run(pytester, venv_python, "--hypothesis-profile=modboat-nightly", "-k", "marked_slow")
    assert proc.returncode == 0 and "1 passed" in proc.stdout, proc.stdout


@pytest.mark.slow
def test_ini_options_choose_the_fixtures_values(pytester, venv_python):
    pytester.makeini("[pytest]\nmodboat_lattice = parallel-3\nmodboat_skip_slow = false\n")
    pytester.makepyfile(test_ini=textwrap.dedent(
        '''
        import pytest

        def test_lattice(modboat_lattice):
            assert modboat_lattice.n == 3 and modboat_lattice.width_x == 3

        @pytest.mark.slow
        def test_slow_runs():
            pass
        '''
    ))
    proc = _run(pytester, venv_python)
    assert proc.returncode == 0 and "2 passed" in proc.stdout, proc.stdout


def test_the_profiles_are_registered_with_hypothesis():
    from hypothesis import settings

    from modboat_verify.testing import pytest_plugin

    for name, values in pytest_plugin.PROFILES.items():
        prof = settings.get_profile(name)
        assert prof.max_examples == values["max_examples"] and prof.print_blob is True


FUZZ_PLUGIN = textwrap.dedent(
    '''
    from modboat_verify.testing.campaign import Target, Violation


    class Odd(Target):
        description = "numbers must be even (a planted failure)"

        def draw(self, rng):
            return {"n": int(rng.integers(0, 100))}

        def check(self, ex):
            return Violation("odd", f"n={ex['n']} is odd", 1.0, "count") if ex["n"] % 2 else None
    '''
)


@pytest.mark.slow
def test_a_fuzz_target_declared_by_an_installed_package_is_selectable(tmp_path, venv_python):
    """Catches ``fuzz --target NAME`` rejecting a target that another package declares as an entry point."""
    pkg = tmp_path / "oddfuzz"
    (pkg / "oddfuzz").mkdir(parents=True)
    (pkg / "oddfuzz" / "__init__.py").write_text(FUZZ_PLUGIN, encoding="utf-8")
    (pkg / "pyproject.toml").write_text(textwrap.dedent(
        '''
        [build-system]
        requires = ["setuptools>=61"]
        build-backend = "setuptools.build_meta"

        [project]
        name = "oddfuzz"
        version = "0.0.1"

        [project.entry-points."modboat_verify.fuzz_targets"]
        odd-numbers = "oddfuzz:Odd"
        '''
    ), encoding="utf-8")
    env = _clean_env()
    r = subprocess.run([str(venv_python), "-m", "pip", "install", "-q", "--disable-pip-version-check", str(pkg)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    proc = subprocess.run([str(venv_python), "-m", "modboat_verify", "fuzz", "--target", "odd-numbers",
                           "--seconds", "0.5", "--seed", "3", "--quiet"],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert proc.returncode == 1, proc.stdout + proc.stderr  # the planted failure was found: the target ran
    assert "odd-numbers" in proc.stdout and "counterexample [odd-numbers] odd" in proc.stdout, proc.stdout
