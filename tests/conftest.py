"""Shared fixtures, and the suite's choice of Hypothesis profile.

The fixtures ``modboat_design``, ``modboat_lattice``, ``modboat_guard`` and the
kernel warm-up, the profiles ``modboat-dev`` (default, quick), ``modboat-ci``
(more examples, a deadline, seed printed) and ``modboat-nightly`` (many
examples, slow tests on), and the ``slow`` marker come from the package's
pytest plugin (:mod:`modboat_verify.testing.pytest_plugin`), which an
installed modboat-verify registers for every project.  Here the profile is
chosen by ``--hypothesis-profile=NAME``, else by
``MODBOAT_HYPOTHESIS_PROFILE=dev|ci|nightly``, else ``modboat-ci`` when
``CI`` is set and ``modboat-dev`` otherwise.  Slow tests run with
``-m slow`` or under the nightly profile.

Nothing here depends on the machine: unless ``MODBOAT_VERIFY_CACHE`` names a
cache, the run gets an empty field cache of its own (shared by the xdist
workers of that run), so no cache left in the user's home by an earlier run or
another version is ever read.
"""

from __future__ import annotations

import os
from importlib import metadata

import pytest

pytest_plugins = ["pytester"]
# Running from a checkout that is not installed (or installed before the plugin existed): load it here.
if not any(ep.value.startswith("modboat_verify.testing.pytest_plugin")
           for ep in metadata.entry_points(group="pytest11")):
    pytest_plugins.append("modboat_verify.testing.pytest_plugin")


def _profile() -> str:
    from modboat_verify.testing.pytest_plugin import PROFILES

    env = os.environ.get("MODBOAT_HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else "dev")
    name = env if env.startswith("modboat-") else f"modboat-{env}"
    if name not in PROFILES:
        raise pytest.UsageError(
            f"MODBOAT_HYPOTHESIS_PROFILE={env!r} is unknown; use dev, ci or nightly (or one of {', '.join(PROFILES)})"
        )
    return name


def pytest_configure(config):
    from hypothesis import settings

    if "MODBOAT_VERIFY_CACHE" not in os.environ and not hasattr(config, "workerinput"):
        # the controller (or a run without xdist) makes the run's cache; xdist workers inherit the variable
        import atexit
        import shutil
        import tempfile

        run_cache = tempfile.mkdtemp(prefix="modboat-verify-test-cache-")
        os.environ["MODBOAT_VERIFY_CACHE"] = run_cache
        atexit.register(shutil.rmtree, run_cache, True)

    if config.getoption("hypothesis_profile", None) is None:  # the command line wins
        settings.load_profile(_profile())
    _fill_kernel_cache(config)


def _fill_kernel_cache(config) -> None:
    """Under xdist, compile the kernels into numba's cache once, in two processes side by side, before the
    workers start; each worker's warm-up then only loads them.  Without this every worker compiles every
    kernel itself, and two workers spend both cores compiling the same code (about 95 s on a fresh clone).
    A process that fails only costs the workers their own compilation: the run goes on."""
    import subprocess
    import sys
    import time

    if hasattr(config, "workerinput") or config.getoption("dist", "no") == "no":
        return
    if config.getoption("collectonly", False):
        return
    from modboat_verify.kernel.warmup import WARMUP_PARTS

    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-c", f"from modboat_verify.kernel.warmup import warmup; "
                               f"warmup({part!r})"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
             for part in WARMUP_PARTS]
    failed = []
    for part, proc in zip(WARMUP_PARTS, procs):
        _, err = proc.communicate()
        if proc.returncode:
            failed.append(f"{part}: exit {proc.returncode}: {err.decode(errors='replace').strip()[-300:]}")
    config._modboat_kernel_cache = (time.perf_counter() - t0, len(procs), failed)


def pytest_report_header(config):
    filled = getattr(config, "_modboat_kernel_cache", None)
    if filled is None:
        return None
    seconds, n, failed = filled
    line = f"modboat-verify tests: numba's cache filled in {seconds:.1f} s by {n} processes before the workers"
    return [line] + [f"  warm-up process failed (workers compile for themselves): {f}" for f in failed]


@pytest.fixture(scope="session", autouse=True)
def _warm_kernels(modboat_warmup):
    """Every test starts with the kernels compiled, before any Hypothesis deadline applies."""


@pytest.fixture(scope="session")
def paper_design(modboat_design):
    return modboat_design
