"""The checker's own reading of design files and design sections, and their hash.

A certificate states its design as sections (``[tail]``, ``[waveform]``, ...)
and their SHA-256.  The checker hashes the sections itself
(:func:`sections_hash`), and reads a design file with the same rule as the
design files of the package (every section it omits takes the paper's
values, and ``[tail]`` keys it omits take the paper's tent or ``r_t``;
``[motors]`` has no default: a file without it declares no motor model), but
with its own copy of the paper's values (:data:`PAPER_SECTIONS`), so that a
design file and a certificate can be compared in full without loading the
design code.  A test holds the copy to the package's values: the checker's
reading of a file hashes as ``TailDesign.from_toml`` of the same file.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from pathlib import Path

from ..errors import ProofError

__all__ = ["PAPER_SECTIONS", "MOTOR_MODELS", "sections_hash", "sections_from_file", "normalise_sections",
           "compare_sections", "motor_model_source"]

#: the paper's design, every section a design file may omit (docs/model.md); the checker's own copy
PAPER_SECTIONS = {
    "tail": {"profile": "tent", "r_t": 0.0762, "r_p": 0.015, "theta_w": 0.62},
    "waveform": {"period_s": 1.5, "period_min_s": 1.0, "period_max_s": 3.0, "amplitude_max_rad": 2.5,
                 "amplitude_deadzone_rad": 0.75},
    "thrust": {"slope_n_per_rad": 0.02, "slope_is_estimate": True},
    "wake": {"alpha": [1.0, 0.72, 0.67], "gamma": [1.0, 1.49, 1.07], "beyond_table": "hold-last"},
    "boat": {"mass_kg": 0.66, "inertia_kg_m2": 0.00205},
    "gains": {"k_pv": 0.6, "k_dv": 0.1, "k_ptheta": 1.0, "k_dtheta": 0.2},
    "drag": {"c_l_kg_per_m": [2.48, 4.67, 7.00, 9.75, 13.7], "c_r_kg_m2": [0.00040, 0.00650, 0.0320, 0.107, 0.307]},
}
MOTOR_MODELS = ("synchronized", "equal-speed", "independent", "phase-locked")
_TAIL_KEYS = {"tent": ("profile", "r_t", "r_p", "theta_w"), "piecewise-linear": ("profile", "r_t", "knots")}
_MOTOR_KEYS = ("model", "slew_rate_rad_per_s", "start_skew_s", "clock_offset_s")
_PI = math.pi
_SNAP = 1e-9


def sections_hash(sections: dict) -> str:
    """SHA-256 of the canonical JSON of design sections (keys sorted, no spaces): the certificate's ``sha256``."""
    try:
        blob = json.dumps(sections, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()
    except (TypeError, ValueError) as exc:
        raise ProofError(f"design sections cannot be hashed: {exc}") from None
    return hashlib.sha256(blob).hexdigest()


def _number(section, key, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ProofError(f"design [{section}] {key}={v!r} must be a finite number")
    return float(v)


def normalise_sections(data: dict, *, fill: bool) -> dict:
    """Sections as a design file's reader keeps them: numbers as floats, knots snapped to +-pi.

    ``fill``: merge the paper's values into what a file omits (a design
    file); without it the sections must be complete (a certificate's).

    Raises
    ------
    ProofError
        An unknown section or key, a value of the wrong type.
    """
    if not isinstance(data, dict):
        raise ProofError(f"design={data!r} must be a table of sections")
    unknown = set(data) - set(PAPER_SECTIONS) - {"motors"}
    if unknown:
        raise ProofError(f"design has unknown section(s) {sorted(unknown)}")
    out = {}
    for s, defaults in PAPER_SECTIONS.items():
        given = data.get(s, {} if fill else None)
        if not isinstance(given, dict):
            raise ProofError(f"design [{s}]={given!r} must be a table")
        if s == "tail":
            profile = given.get("profile", "tent" if fill else None)
            if profile not in _TAIL_KEYS:
                raise ProofError(f"design [tail] profile={profile!r} is unknown to the checker")
            keys = _TAIL_KEYS[profile]
            base = {"profile": profile, "r_t": defaults["r_t"]}
            if profile == "tent":
                base.update({k: defaults[k] for k in ("r_p", "theta_w")})
            merged = {**base, **given} if fill else dict(given)
        else:
            keys = tuple(defaults)
            merged = {**defaults, **given} if fill else dict(given)
        bad = set(merged) - set(keys)
        missing = set(keys) - set(merged)
        if bad or missing:
            raise ProofError(f"design [{s}] has keys {sorted(merged)}; the checker reads {sorted(keys)}")
        sec = {}
        for k in keys:
            v = merged[k]
            if k in ("profile", "beyond_table"):
                if not isinstance(v, str):
                    raise ProofError(f"design [{s}] {k}={v!r} must be a string")
                sec[k] = v
            elif k == "slope_is_estimate":
                if not isinstance(v, bool):
                    raise ProofError(f"design [{s}] {k}={v!r} must be true or false")
                sec[k] = v
            elif k == "knots":
                if not isinstance(v, list):
                    raise ProofError(f"design [tail] knots={v!r} must be a list of [delta_rad, r_m] pairs")
                kn = []
                for i, pair in enumerate(v):
                    if not isinstance(pair, (list, tuple)) or len(pair) != 2:
                        raise ProofError(f"design [tail] knots[{i}]={pair!r} must be a pair [delta_rad, r_m]")
                    d = _number("tail", f"knots[{i}].delta", pair[0])
                    if abs(d - _PI) < _SNAP:
                        d = _PI
                    elif abs(d + _PI) < _SNAP:
                        d = -_PI
                    kn.append([d, _number("tail", f"knots[{i}].r", pair[1])])
                sec[k] = kn
            elif isinstance(v, list):
                sec[k] = [_number(s, f"{k}[{i}]", x) for i, x in enumerate(v)]
            else:
                sec[k] = _number(s, k, v)
        out[s] = sec
    motors = data.get("motors")
    if motors is not None:
        if not isinstance(motors, dict) or set(motors) - set(_MOTOR_KEYS) or "model" not in motors:
            raise ProofError(f"design [motors]={motors!r} must declare model (and optionally "
                             f"{', '.join(_MOTOR_KEYS[1:])})")
        if motors["model"] not in MOTOR_MODELS:
            raise ProofError(f"design [motors] model={motors['model']!r} is unknown; known: {list(MOTOR_MODELS)}")
        m = {"model": motors["model"]}
        for key in _MOTOR_KEYS[1:]:  # in the order the package writes them, so the hashes agree
            if motors.get(key) is not None:
                m[key] = _number("motors", key, motors[key])
        out["motors"] = m
    return out


def sections_from_file(path) -> dict:
    """A design file read as the package's design files are: omitted sections and keys take the paper's values."""
    import tomllib

    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ProofError(f"design file {str(p)!r} cannot be read: {exc}") from None
    data = copy.deepcopy(data)
    name = data.pop("name", None)
    if name is not None and not isinstance(name, str):
        raise ProofError(f"design file {str(p)!r}: name={name!r} must be a string")
    return normalise_sections(data, fill=True)


def compare_sections(ours: dict, theirs: dict, what: str) -> list[str]:
    """Every field in which two normalised designs differ, motor model included, as problems."""
    out = []
    for s in sorted(set(ours) | set(theirs)):
        a, b = ours.get(s), theirs.get(s)
        if a == b:
            continue
        if a is None or b is None:
            out.append(f"{what}: section [{s}] is {'absent' if b is None else 'present'} in the certificate but "
                       f"{'absent' if a is None else 'present'} in the file ({a if a is not None else b!r})")
            continue
        for k in sorted(set(a) | set(b)):
            if a.get(k) != b.get(k):
                out.append(f"{what}: [{s}] {k} is {b.get(k)!r} in the certificate, {a.get(k)!r} in the file")
    return out


def motor_model_source(sections: dict, transition: str) -> str:
    """How a verdict's motor model relates to the design: ``declared``, ``assumed`` (none declared) or ``given``."""
    declared = (sections.get("motors") or {}).get("model")
    if declared is None:
        return "assumed" if transition == "independent" else "given"
    return "declared" if transition == declared else "given"
