"""The examples in the package's docstrings run and print what they say.

Every docstring example of every module under ``modboat_verify`` is one test:
an example that states a wrong figure, or no longer runs, fails here.  The
examples that take more than about a second (they run a guard, a campaign or
an experiment) are in the slow tier.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import modboat_verify

# examples over about 1 s on the project's machine: run with -m slow
SLOW = {
    "modboat_verify.runtime.guard.Guard",
    "modboat_verify.testing.strategies.cycle_commands",
    "modboat_verify.testing.strategies.general_commands",
    "modboat_verify.testing.strategies.commands",
    "modboat_verify.testing.strategies.designs",
    "modboat_verify.identification.identify.simulate_swim",
    "modboat_verify.identification.identify.ar1_noise",
    "modboat_verify.sim.experiments.run_experiments",
    "modboat_verify.proof.obligations.obligation_x",
    "modboat_verify.testing.fuzz.run_campaign",
}

# modules whose import needs an optional extra
OPTIONAL: set[str] = set()


def _examples():
    finder = doctest.DocTestFinder(exclude_empty=True)
    found = []
    for info in pkgutil.walk_packages(modboat_verify.__path__, "modboat_verify."):
        if info.name in OPTIONAL or info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for test in finder.find(module, info.name):
            if test.examples and test.name.startswith(info.name):
                found.append(test)
    return sorted(found, key=lambda t: t.name)


EXAMPLES = _examples()


def test_the_package_has_examples():
    # a finder that found nothing would pass every test below vacuously
    assert len(EXAMPLES) >= 100, len(EXAMPLES)
    names = {t.name for t in EXAMPLES}
    assert SLOW <= names, sorted(SLOW - names)


@pytest.mark.parametrize(
    "test", [pytest.param(t, id=t.name, marks=[pytest.mark.slow] if t.name in SLOW else []) for t in EXAMPLES])
def test_docstring_example(test):
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    out: list[str] = []
    result = runner.run(test, out=out.append, clear_globs=True)
    assert result.failed == 0, "".join(out)
