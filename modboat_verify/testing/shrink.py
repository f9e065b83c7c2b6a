"""Counterexample values: their JSON encoding and the generic shrinker that makes them small."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable

import numpy as np

from .campaign import Invalid, Target

__all__ = ['shrink', 'encode_json', 'decode_json']


# ====================================================================== JSON
def encode_json(value):
    """A JSON-ready copy of ``value`` in which non-finite floats become ``{"$float": "nan"|"inf"|"-inf"}``."""
    if isinstance(value, float) and not math.isfinite(value):
        return {"$float": "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")}
    if isinstance(value, (np.floating,)):
        return encode_json(float(value))
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.ndarray):
        return encode_json(value.tolist())
    if isinstance(value, dict):
        return {str(k): encode_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [encode_json(v) for v in value]
    return value


def decode_json(value):
    """Inverse of :func:`encode_json`."""
    if isinstance(value, dict):
        if set(value) == {"$float"}:
            return float(value["$float"])
        return {k: decode_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [decode_json(v) for v in value]
    return value


def _canonical(example) -> str:
    return json.dumps(encode_json(example), sort_keys=True, separators=(",", ":"), allow_nan=False)


# ====================================================================== shrinking
def _num_cost(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return 0.0
    if isinstance(v, float) and not math.isfinite(v):
        return 30.0
    if v == 0:
        return 0.0
    if float(v).is_integer():
        return 1.0 + math.log10(abs(v) + 1.0) + (0.5 if v < 0 else 0.0)
    digits = len(repr(abs(float(v))).replace(".", "").replace("e", "").lstrip("0-"))
    return 2.0 + min(digits, 17) + math.log10(abs(v) + 1.0) + (0.5 if v < 0 else 0.0)


def _cost(x) -> tuple:
    """Shrink order: fewer leaves first, then simpler numbers (Hypothesis-like)."""
    leaves = 0
    numeric = 0.0
    stack = [x]
    while stack:
        v = stack.pop()
        if isinstance(v, dict):
            stack.extend(v.values())
        elif isinstance(v, list):
            leaves += 1
            stack.extend(v)
        else:
            leaves += 1
            numeric += _num_cost(v)
    return (leaves, round(numeric, 9))


def _generic_simpler(v) -> list:
    if isinstance(v, bool):
        return []
    if isinstance(v, int):
        out = [0]
        if v < 0:
            out.append(-v)
        h = v
        while abs(h) > 1:
            h = int(h / 2)
            out.append(h)
        return out
    if isinstance(v, float):
        if not math.isfinite(v):
            return [0.0]
        if v == 0.0:
            return [0.0] if math.copysign(1.0, v) < 0 else []
        out = [0.0]
        if v < 0:
            out.append(-v)
        for s in range(1, 16):
            r = float(f"{v:.{s}g}")
            if r != v:
                out.append(r)
        if abs(v) >= 1:
            out.append(float(math.trunc(v)))
        # Step the leading digits toward zero (0.9 -> 0.8 -> ...), as an integer shrinker would.
        e = math.floor(math.log10(abs(v)))
        for sig in (1, 2, 3):
            unit = 10.0 ** (e - sig + 1)
            r = float(f"{v - math.copysign(unit, v):.{sig + 1}g}")
            if r != v and (r == 0 or math.copysign(1.0, r) == math.copysign(1.0, v)):
                out.append(r)
        h = v
        for _ in range(6):
            h /= 2.0
            out.append(h)
        return out
    return []


def _paths(x, prefix=()):
    """Every (path, container-kind) in x: numbers and lists."""
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(x, list):
        yield prefix, "list"
        for i, v in enumerate(x):
            yield from _paths(v, prefix + (i,))
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        yield prefix, "number"


def _get(x, path):
    for p in path:
        x = x[p]
    return x


def _set(x, path, value):
    y = json.loads(json.dumps(encode_json(x)))
    y = decode_json(y)
    if not path:
        return value
    c = y
    for p in path[:-1]:
        c = c[p]
    c[path[-1]] = value
    return y


def shrink(example, fails: Callable[[object], bool], *, target: Target | None = None, max_checks: int = 3000,
           deadline: float | None = None) -> tuple[object, int]:
    """Greedily shrink ``example`` while ``fails(candidate)`` stays true.

    Parameters
    ----------
    example : JSON-ready value
        Must fail.
    fails : callable
        True when a candidate still shows the same violation.
    target : Target, optional
        Supplies structure-aware candidates and per-field simplifications.
    max_checks : int
        Most calls of ``fails``.
    deadline : float, optional
        ``time.monotonic()`` after which shrinking stops.

    Returns
    -------
    (example, checks)
        The smallest failing example found (by leaves, then number
        simplicity) and the number of checks spent.

    Examples
    --------
    >>> shrink({"xs": [5.25, 3.0, 7.0]}, lambda e: sum(e["xs"]) > 6)[0]
    {'xs': [7.0]}
    """
    best = example
    best_cost = _cost(best)
    checks = 0

    def out_of_budget():
        return checks >= max_checks or (deadline is not None and time.monotonic() > deadline)

    def attempt(cand) -> bool:
        nonlocal best, best_cost, checks
        c = _cost(cand)
        if c >= best_cost:
            return False
        checks += 1
        try:
            ok = bool(fails(cand))
        except Invalid:
            ok = False
        if ok:
            best, best_cost = cand, c
        return ok

    improved = True
    while improved and not out_of_budget():
        improved = False
        if target is not None:
            for cand in target.shrink_candidates(best):
                if out_of_budget():
                    break
                if attempt(cand):
                    improved = True
                    break
            if improved:
                continue
        # Lists: delete chunks, largest first.
        for path, kind in list(_paths(best)):
            if kind != "list" or out_of_budget():
                continue
            try:
                lst = _get(best, path)
            except (KeyError, IndexError, TypeError):
                continue
            size = len(lst) // 2
            while size >= 1 and not out_of_budget():
                i = 0
                while i + size <= len(lst) and not out_of_budget():
                    cand = _set(best, path, lst[:i] + lst[i + size:])
                    if attempt(cand):
                        improved = True
                        lst = _get(best, path)
                    else:
                        i += size
                size //= 2
        # Numbers: simpler values.
        for path, kind in list(_paths(best)):
            if kind != "number" or out_of_budget():
                continue
            try:
                v = _get(best, path)
            except (KeyError, IndexError, TypeError):
                continue
            cands = target.simpler_values(path, v) if target is not None else None
            if cands is None:
                cands = _generic_simpler(v)
            for s in cands:
                if out_of_budget():
                    break
                if s == v and type(s) is type(v):
                    continue
                if attempt(_set(best, path, s)):
                    improved = True
                    break
    return best, checks
