"""Where modboat-verify keeps what it computes once, and how big that may grow.

Two caches:

``fields``
    The clearance-field samples (``field-*.npy``, about 8 MB per outline and
    pair kind at the default 1024 x 1024 grid; designs that differ only in
    wake tables, waveform, motors or margin share them) in
    ``$MODBOAT_VERIFY_CACHE``, default ``~/.cache/modboat-verify``; set
    ``MODBOAT_VERIFY_CACHE=`` (empty) to keep nothing on disk.  The directory
    is kept under ``$MODBOAT_VERIFY_CACHE_MAX_MB`` (default 256 MB): after
    every write, the least recently used fields are deleted until it fits
    (a field that is used again is rebuilt, which costs about a second).
``numba``
    numba's compiled kernels (``*.nbi`` index and ``*.nbc`` code files), where
    numba puts them: ``$NUMBA_CACHE_DIR`` when it is set, otherwise the
    ``__pycache__`` folders beside the package's kernel modules.  A few MB,
    one set per Python version and source path; clearing them costs one
    recompilation (tens of seconds).

``modboat-verify cache info`` prints both; ``modboat-verify cache clear``
empties them.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "DEFAULT_MAX_MB",
    "CacheInfo",
    "cache_dir",
    "max_bytes",
    "field_files",
    "numba_files",
    "cache_info",
    "clear_cache",
    "prune",
    "touch",
]

#: Default bound of the field cache, MB (``MODBOAT_VERIFY_CACHE_MAX_MB`` overrides it).
DEFAULT_MAX_MB = 256.0

#: Package modules whose numba kernels are cached (``cache=True``).
_KERNEL_MODULES = ("kernel/_kernels.py", "kernel/_region.py", "runtime/_guard_kernels.py")


def cache_dir(create: bool = True) -> Path | None:
    """The field cache directory, or None when disabled (``MODBOAT_VERIFY_CACHE`` set empty) or not creatable."""
    env = os.environ.get("MODBOAT_VERIFY_CACHE")
    if env == "":
        return None
    base = Path(env).expanduser() if env else Path.home() / ".cache" / "modboat-verify"
    if create:
        try:
            base.mkdir(parents=True, exist_ok=True)
        except OSError:
            return None
    return base


def max_bytes() -> int:
    """The field cache's bound in bytes, from ``MODBOAT_VERIFY_CACHE_MAX_MB`` (default 256 MB).

    Raises
    ------
    ValueError
        The variable is set but is not a finite number of MB >= 0.
    """
    text = os.environ.get("MODBOAT_VERIFY_CACHE_MAX_MB", "")
    if not text.strip():
        return int(DEFAULT_MAX_MB * 1e6)
    try:
        mb = float(text)
    except ValueError:
        raise ValueError(f"MODBOAT_VERIFY_CACHE_MAX_MB={text!r} must be a number of MB") from None
    if not (math.isfinite(mb) and mb >= 0):
        raise ValueError(f"MODBOAT_VERIFY_CACHE_MAX_MB={text!r} must be a finite size >= 0 in MB")
    return int(mb * 1e6)


def field_files(directory: Path | None = None) -> list[Path]:
    """The field files in the cache, least recently used first."""
    d = cache_dir(create=False) if directory is None else Path(directory)
    if d is None or not d.is_dir():
        return []
    out = []
    for p in d.glob("field-*.npy"):
        try:
            out.append((p.stat().st_mtime, p))
        except OSError:  # deleted meanwhile by another process
            continue
    return [p for _, p in sorted(out)]


def _numba_dirs() -> list[Path]:
    root = Path(__file__).resolve().parents[1]
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        # numba mirrors the source tree under NUMBA_CACHE_DIR; our modules' folders end in these parts.
        base = Path(env)
        return sorted({p.parent for m in _KERNEL_MODULES for p in base.rglob(Path(m).stem + ".*.nbi")})
    return sorted({(root / m).parent / "__pycache__" for m in _KERNEL_MODULES})


def numba_files() -> list[Path]:
    """numba's cache files of the package's kernels."""
    stems = tuple(Path(m).stem + "." for m in _KERNEL_MODULES)
    out = []
    for d in _numba_dirs():
        if d.is_dir():
            out += [p for p in d.iterdir() if p.suffix in (".nbi", ".nbc") and p.name.startswith(stems)]
    return sorted(out)


def _size(files) -> int:
    total = 0
    for p in files:
        try:
            total += p.stat().st_size
        except OSError:
            pass
    return total


@dataclass(frozen=True)
class CacheInfo:
    """What :func:`cache_info` reports (sizes in bytes)."""

    field_dir: Path | None
    field_files: int
    field_bytes: int
    max_bytes: int
    numba_dirs: tuple[Path, ...]
    numba_files: int
    numba_bytes: int

    def to_dict(self) -> dict:
        return {
            "fields": {"dir": None if self.field_dir is None else str(self.field_dir), "files": self.field_files,
                       "bytes": self.field_bytes, "max_bytes": self.max_bytes,
                       "env": "MODBOAT_VERIFY_CACHE, MODBOAT_VERIFY_CACHE_MAX_MB"},
            "numba": {"dirs": [str(d) for d in self.numba_dirs], "files": self.numba_files,
                      "bytes": self.numba_bytes, "env": "NUMBA_CACHE_DIR"},
        }


def cache_info() -> CacheInfo:
    """Where the caches live and how big they are."""
    d = cache_dir(create=False)
    ff = field_files(d) if d is not None else []
    nf = numba_files()
    return CacheInfo(d, len(ff), _size(ff), max_bytes(), tuple(_numba_dirs()), len(nf), _size(nf))


def clear_cache(*, fields: bool = True, numba: bool = False) -> tuple[int, int]:
    """Delete the cached fields (and, with ``numba=True``, the compiled kernels); returns ``(files, bytes)``."""
    files = (field_files() if fields else []) + (numba_files() if numba else [])
    n = b = 0
    for p in files:
        try:
            size = p.stat().st_size
            p.unlink()
        except OSError:
            continue
        n += 1
        b += size
    return n, b


def prune(directory: Path | None = None, limit: int | None = None, *, keep: Path | None = None) -> int:
    """Delete the least recently used fields until the cache is within ``limit`` bytes; returns files deleted.

    ``keep`` (the file just written) is never deleted, even if it alone is over the limit.
    """
    d = cache_dir(create=False) if directory is None else Path(directory)
    if d is None:
        return 0
    limit = max_bytes() if limit is None else int(limit)
    files = field_files(d)
    sizes = {}
    for p in files:
        try:
            sizes[p] = p.stat().st_size
        except OSError:
            pass
    total = sum(sizes.values())
    deleted = 0
    for p in files:
        if total <= limit:
            break
        if keep is not None and p == keep or p not in sizes:
            continue
        try:
            p.unlink()
        except OSError:
            continue
        total -= sizes[p]
        deleted += 1
    return deleted


def touch(path: Path) -> None:
    """Mark a field as just used (its mtime orders the pruning)."""
    try:
        os.utime(path)
    except OSError:
        pass
