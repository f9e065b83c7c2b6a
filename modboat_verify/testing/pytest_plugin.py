"""The pytest plugin of modboat-verify, loaded in every project that installs the package (entry point ``pytest11``).

What it gives a test suite:

- fixtures ``modboat_design`` (the paper's :class:`~modboat_verify.TailDesign`,
  or the design file named by the ini option ``modboat_design``),
  ``modboat_lattice`` (the paper's L, or the configuration named by
  ``modboat_lattice``), both session-scoped (a design and a lattice never
  change, so ``@given`` tests may take them), ``modboat_guard`` (a fresh
  :class:`~modboat_verify.Guard` for them, function-scoped: a guard remembers
  the previous cycle; under ``@given`` make one per example instead,
  ``with Guard(modboat_lattice, modboat_design) as guard:``, since Hypothesis
  refuses a function-scoped fixture that its examples would share) and
  ``modboat_warmup`` (compiles or
  loads every numba kernel once per session, so that no Hypothesis deadline
  pays for compilation; the other fixtures request it, and the ini option
  ``modboat_warmup = true`` makes every test request it);
- the Hypothesis settings profiles ``modboat-dev``, ``modboat-ci`` and
  ``modboat-nightly``, registered with Hypothesis, so that
  ``pytest --hypothesis-profile=modboat-ci`` selects one;
- Hypothesis type strategies for ``TailDesign``, ``Lattice``, ``CycleCommand``
  and ``BoatCommand``, so that ``st.from_type`` draws valid values;
- the ``slow`` marker: slow tests are skipped unless ``-m`` selects them
  (``pytest -m slow``) or the ``modboat-nightly`` profile is active; the ini
  option ``modboat_skip_slow = false`` runs them always.

Disable the plugin with ``-p no:modboat_verify``.
"""

from __future__ import annotations

import pytest

__all__ = [
    "PROFILES",
    "register_profiles",
    "active_profile",
    "modboat_warmup",
    "modboat_design",
    "modboat_lattice",
    "modboat_guard",
]

#: The profiles' settings: quick at a desk, more examples with a deadline in CI, many at night.
#: The default test tier runs under ``modboat-dev`` (or ``modboat-ci`` where ``CI`` is set) and must stay within
#: minutes on 2 cores; the nightly profile is the one that searches hard.
#: The CI deadline (ms) is loose on purpose: CI machines are shared, and one example of a guard session
#: with its shapely judge takes about 1 s on an idle 2-core machine and 4-5 s on a loaded one; the
#: deadline is there to catch an example that compiles a kernel or hangs, not to time the code.
PROFILES: dict[str, dict] = {
    "modboat-dev": {"max_examples": 30, "deadline": None},
    "modboat-ci": {"max_examples": 60, "deadline": 10_000},
    "modboat-nightly": {"max_examples": 2000, "deadline": None},
}

_SLOW_HELP = (
    "slow: long-running property or sweep; skipped unless selected with -m slow or run under "
    "--hypothesis-profile=modboat-nightly"
)


def register_profiles() -> None:
    """Register :data:`PROFILES` with ``hypothesis.settings.register_profile`` (idempotent).

    Every profile prints the blob that reproduces a failing example and does
    not fail a test for being slow to generate data.
    """
    try:
        from hypothesis import HealthCheck, settings
    except ImportError:  # Hypothesis not installed: nothing to register
        return
    for name, values in PROFILES.items():
        settings.register_profile(name, print_blob=True, suppress_health_check=[HealthCheck.too_slow], **values)


register_profiles()  # at import, before Hypothesis's own plugin reads --hypothesis-profile


def active_profile() -> str | None:
    """Name of the Hypothesis profile in force (None without Hypothesis)."""
    try:
        from hypothesis import settings
    except ImportError:
        return None
    name = getattr(settings, "get_current_profile_name", None)  # public since Hypothesis 6.1xx
    return name() if name is not None else getattr(settings, "_current_profile", None)


# ---------------------------------------------------------------------- hooks
def pytest_addoption(parser):
    parser.addini("modboat_design", "design file (TOML) for the modboat_design fixture; default the paper's",
                  default="")
    parser.addini("modboat_lattice", "configuration file or embedded name for the modboat_lattice fixture",
                  default="L")
    parser.addini("modboat_warmup", "compile the numba kernels before the first test (true/false)", type="bool",
                  default=False)
    parser.addini("modboat_skip_slow", "skip tests marked slow unless -m selects them (true/false)", type="bool",
                  default=True)


def pytest_configure(config):
    config.addinivalue_line("markers", _SLOW_HELP)
    try:
        import hypothesis  # noqa: F401
    except ImportError:
        return
    from . import strategies  # noqa: F401  (registers the type strategies)


def pytest_report_header(config):
    prof = active_profile()
    if prof is None:
        return None
    return f"modboat-verify: hypothesis profile {prof!r} (profiles: {', '.join(PROFILES)})"


def _slow_selected(config) -> bool:
    expr = config.getoption("markexpr", "") or ""
    return "slow" in expr and "not slow" not in expr


def pytest_collection_modifyitems(config, items):
    if not config.getini("modboat_skip_slow") or _slow_selected(config) or active_profile() == "modboat-nightly":
        return
    skip = pytest.mark.skip(reason="slow: select with -m slow, or run --hypothesis-profile=modboat-nightly")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def modboat_warmup():
    """Compile (or load from numba's cache) every kernel once; returns the seconds it took."""
    import time

    from ..kernel.warmup import warmup

    t0 = time.perf_counter()
    warmup()
    return time.perf_counter() - t0


@pytest.fixture(scope="session", autouse=True)
def _modboat_autouse_warmup(request):
    if request.config.getini("modboat_warmup"):
        request.getfixturevalue("modboat_warmup")


@pytest.fixture(scope="session")
def modboat_design(request, modboat_warmup):
    """The paper's tail design, or the one in the file the ini option ``modboat_design`` names."""
    from ..model.design import TailDesign

    path = request.config.getini("modboat_design")
    if path:
        from pathlib import Path

        p = Path(path)
        if not p.is_absolute():
            p = Path(str(request.config.rootpath)) / p
        return TailDesign.from_toml(p)
    return TailDesign.modboat()


@pytest.fixture(scope="session")
def modboat_lattice(request, modboat_design):
    """The paper's L pentomino, or the configuration the ini option ``modboat_lattice`` names."""
    from ..model.lattice import Lattice

    return Lattice.from_file(request.config.getini("modboat_lattice") or "L", design=modboat_design)


@pytest.fixture
def modboat_guard(modboat_lattice, modboat_design):
    """A fresh runtime guard (no margin, the design's motor model, at rest) for the lattice and design fixtures.

    Function-scoped, because a guard keeps state (the previous cycle's
    command).  Under Hypothesis's ``@given`` do not request it (every example
    would share one guard, and the ``function_scoped_fixture`` health check
    fails the test): take the session-scoped ``modboat_design`` and
    ``modboat_lattice`` and make a guard per example in the test body,
    ``with Guard(modboat_lattice, modboat_design) as guard: ...``
    (examples/pytest_project).
    """
    from ..runtime.guard import Guard

    g = Guard(modboat_lattice, modboat_design)
    yield g
    g.close()
