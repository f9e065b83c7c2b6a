"""Project furniture that can go stale: the API reference (docs/api.md) and the one place of the version."""

from __future__ import annotations

import importlib.util
import re
import tomllib
from importlib import metadata
from pathlib import Path

import modboat_verify

ROOT = Path(__file__).resolve().parents[1]


def _make_api():
    spec = importlib.util.spec_from_file_location("make_api", ROOT / "docs" / "make_api.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_api_reference_is_up_to_date():
    text = _make_api().render()
    current = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    assert current == text, "docs/api.md is out of date: run python docs/make_api.py"


def test_the_api_reference_has_every_public_name_once():
    current = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    headings = re.findall(r"^### `([^`]+)`$", current, flags=re.M)
    public = [n for n in modboat_verify.__all__ if n != "__version__"]
    assert sorted(headings) == sorted(public)


def test_the_version_is_written_in_one_place():
    py = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" not in py["project"] and "version" in py["project"]["dynamic"]
    assert py["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "modboat_verify._version.__version__"}
    assert metadata.version("modboat-verify") == modboat_verify.__version__
    cff = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert f"\nversion: {modboat_verify.__version__}\n" in cff, "CITATION.cff names another version"
    assert f"## [{modboat_verify.__version__}]" in (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
