"""The on-disk caches: where they live (MODBOAT_VERIFY_CACHE), the size bound, info and clear."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from modboat_verify import TailDesign, cli
from modboat_verify.kernel import cache
from modboat_verify.kernel.checker import clearance_field


@pytest.fixture
def cache_tmp(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("MODBOAT_VERIFY_CACHE", str(d))
    monkeypatch.delenv("MODBOAT_VERIFY_CACHE_MAX_MB", raising=False)
    return d


def _fake(d, name, size, mtime):
    p = d / f"field-{name}.npy"
    p.write_bytes(b"\0" * size)
    os.utime(p, (mtime, mtime))
    return p


def test_prune_deletes_the_least_recently_used_first(cache_tmp):
    cache_tmp.mkdir()
    old, mid, new = (_fake(cache_tmp, n, 1000, t) for n, t in (("a", 1e9), ("b", 2e9), ("c", 3e9)))
    (cache_tmp / "notes.txt").write_text("not ours")
    assert cache.prune(limit=2000) == 1
    assert not old.exists() and mid.exists() and new.exists() and (cache_tmp / "notes.txt").exists()
    assert cache.prune(limit=0, keep=new) == 1 and new.exists() and not mid.exists()


def test_a_written_field_keeps_the_cache_within_its_bound(cache_tmp, monkeypatch):
    """Catches a cache that grows without bound (it reached 169 MB in one session)."""
    monkeypatch.setenv("MODBOAT_VERIFY_CACHE_MAX_MB", "0.2")  # one 128 x 128 field is 131 kB
    design = TailDesign.modboat().replace(tail={"r_p": 0.0151})  # a design no other test has cached
    clearance_field(design, "horizontal", 128)
    first = cache.field_files()
    assert len(first) == 1
    clearance_field(design, "diagonal-right", 128)
    now = cache.field_files()
    assert len(now) == 1 and now[0] != first[0]  # the older one went, the one just written stayed
    assert cache.cache_info().field_bytes <= 0.2e6


def test_a_used_field_is_recent(cache_tmp):
    design = TailDesign.modboat().replace(tail={"r_p": 0.0152})
    clearance_field(design, "horizontal", 64)
    (p,) = cache.field_files()
    os.utime(p, (1e9, 1e9))
    from modboat_verify.kernel.checker import _grid_samples

    s = _grid_samples(design, "horizontal", 64)
    assert s.shape == (64, 64) and np.isfinite(s).all()
    assert p.stat().st_mtime > 1e9 + 1


@pytest.mark.parametrize("value", ["lots", "-1", "nan", "inf"])
def test_a_bad_bound_names_the_variable(monkeypatch, value):
    monkeypatch.setenv("MODBOAT_VERIFY_CACHE_MAX_MB", value)
    with pytest.raises(ValueError, match="MODBOAT_VERIFY_CACHE_MAX_MB"):
        cache.max_bytes()


def test_cli_info_and_clear(cache_tmp, capsys):
    cache_tmp.mkdir()
    _fake(cache_tmp, "x", 5000, 1e9)
    assert cli.main(["cache", "info"]) == 0
    out = capsys.readouterr().out
    assert str(cache_tmp) in out and "1 files" in out and "MB" in out and "numba kernels" in out
    assert cli.main(["cache", "info", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["fields"]["dir"] == str(cache_tmp) and d["fields"]["bytes"] == 5000
    assert d["fields"]["max_bytes"] == 256_000_000
    assert cli.main(["cache", "clear", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"deleted_files": 1, "deleted_bytes": 5000}
    assert cache.field_files() == []


def test_an_empty_variable_disables_the_cache(monkeypatch, capsys):
    monkeypatch.setenv("MODBOAT_VERIFY_CACHE", "")
    assert cache.cache_dir() is None and cache.field_files() == []
    assert cli.main(["cache", "info"]) == 0
    assert "disabled" in capsys.readouterr().out


def test_numba_files_are_found_beside_the_kernels(monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    files = cache.numba_files()
    assert files, "the session warm-up compiled the kernels with cache=True"
    assert all(p.suffix in (".nbi", ".nbc") for p in files)


def test_designs_with_one_outline_share_their_fields(cache_tmp):
    """Wake tables, waveform and margin do not change a pair's clearance: one field file, the same samples; a
    different outline gets its own."""
    from modboat_verify.kernel.checker import _grid_samples, _SAMPLES

    base = TailDesign.modboat().replace(tail={"r_p": 0.0153})
    other_wake = base.replace(wake={"gamma": [1.0, 2.0, 1.07]}, waveform={"amplitude_max_rad": 2.0})
    _SAMPLES.clear()
    a = _grid_samples(base, "horizontal", 32)
    b = _grid_samples(other_wake, "horizontal", 32)
    assert b is a and len(cache.field_files()) == 1
    _SAMPLES.clear()
    c = _grid_samples(other_wake, "horizontal", 32)  # read back from the file
    assert c.tobytes() == a.tobytes()
    d = _grid_samples(base.replace(tail={"r_p": 0.0154}), "horizontal", 32)
    assert len(cache.field_files()) == 2 and d.tobytes() != a.tobytes()
    with pytest.raises(ValueError):
        a[0, 0] = 1.0  # shared: read-only
