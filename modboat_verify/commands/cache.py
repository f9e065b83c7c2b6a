"""``modboat-verify cache info`` and ``modboat-verify cache clear``: the on-disk caches, where they live, their size."""

from __future__ import annotations

import json

__all__ = ["register", "run_info", "run_clear"]


def _mb(b: int) -> str:
    return f"{b / 1e6:.1f} MB"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "cache",
        help="where the clearance-field and numba caches live, their size, and clearing them",
        description=(
            "Clearance fields are cached in $MODBOAT_VERIFY_CACHE (default ~/.cache/modboat-verify; empty: no "
            "cache), kept under $MODBOAT_VERIFY_CACHE_MAX_MB (default 256 MB) by deleting the least recently "
            "used; numba's compiled kernels live in $NUMBA_CACHE_DIR or beside the package's kernel modules."
        ),
    )
    sub = p.add_subparsers(dest="cache_command", metavar="ACTION", required=True)
    i = sub.add_parser("info", help="print the caches' locations, file counts and sizes (MB)")
    i.add_argument("--json", action="store_true", help="print JSON (sizes in bytes)")
    i.set_defaults(func=run_info)
    c = sub.add_parser("clear", help="delete the cached clearance fields (rebuilt on demand)")
    c.add_argument("--numba", action="store_true",
                   help="also delete numba's compiled kernels (the next run recompiles, tens of seconds)")
    c.add_argument("--json", action="store_true", help="print JSON")
    c.set_defaults(func=run_clear)


def run_info(args) -> int:
    from ..kernel.cache import cache_info

    info = cache_info()
    if args.json:
        print(json.dumps(info.to_dict(), indent=2))
        return 0
    where = "disabled (MODBOAT_VERIFY_CACHE is empty)" if info.field_dir is None else str(info.field_dir)
    print(f"clearance fields: {where}")
    print(f"  {info.field_files} files, {_mb(info.field_bytes)} of at most {_mb(info.max_bytes)} "
          "(MODBOAT_VERIFY_CACHE_MAX_MB)")
    print(f"numba kernels: {', '.join(str(d) for d in info.numba_dirs) or 'none'}")
    print(f"  {info.numba_files} files, {_mb(info.numba_bytes)}")
    return 0


def run_clear(args) -> int:
    from ..kernel.cache import clear_cache

    n, b = clear_cache(fields=True, numba=args.numba)
    if args.json:
        print(json.dumps({"deleted_files": n, "deleted_bytes": b}))
    else:
        what = "clearance fields and numba kernels" if args.numba else "clearance fields"
        print(f"deleted {n} files ({_mb(b)}) of cached {what}")
    return 0
