"""Shared fixtures, Hypothesis profiles and the kernel warm-up.

Profiles: ``dev`` (default, quick), ``ci`` (more examples, derandomised off,
seed printed), ``nightly`` (many examples, slow tests on).  Choose with
``MODBOAT_HYPOTHESIS_PROFILE``; ``CI=true`` selects ``ci`` when unset.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "dev",
    max_examples=60,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "ci",
    max_examples=150,
    deadline=2000,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "nightly",
    max_examples=2000,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)

PROFILE = os.environ.get("MODBOAT_HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else "dev")
settings.load_profile(PROFILE)


def pytest_report_header(config):
    return f"hypothesis profile: {PROFILE} (MODBOAT_HYPOTHESIS_PROFILE); the seed of each failing example is printed"


def pytest_collection_modifyitems(config, items):
    if PROFILE == "nightly":
        return
    skip = pytest.mark.skip(reason="slow: runs in the nightly profile (MODBOAT_HYPOTHESIS_PROFILE=nightly)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session", autouse=True)
def _warm_kernels():
    """Compile (or load from cache) every numba kernel before any Hypothesis deadline applies."""
    try:
        from modboat_verify import warmup
    except ImportError:  # kernel module not built yet
        return
    warmup()


@pytest.fixture(scope="session")
def paper_design():
    from modboat_verify import TailDesign

    return TailDesign.modboat()
