"""The numeric parameters a sweep or a hint may vary, and how each one changes a design.

A parameter is named as the user writes it on the command line:

============== ========= ==========================================================
name           unit      what it changes
============== ========= ==========================================================
``r_p``        m         tent tail: protrusion of the tip beyond ``r_t``
``theta_w``    rad       tent tail: angle at which the radius is back to ``r_t``
``r_t``        m         top-body radius (lattice pitch ``2 r_t``)
``A_max``      rad       amplitude cap of the waveform
``knot[i].r``  m         piecewise-linear tail: radius of knot ``i`` (from 0)
``knot[i].delta`` rad    piecewise-linear tail: angle of knot ``i``
``gamma(k)``   ``-``      wake compensation factor for wake position ``k`` (from 1)
``alpha(k)``   ``-``      thrust proportion for wake position ``k``
``margin``     m         clearance that counts as safe
``margin_mm``  mm        the same, in mm (the command line's unit)
============== ========= ==========================================================

:func:`apply_parameters` returns the changed design and margin, re-validated
by :class:`~modboat_verify.model.design.TailDesign`; an inadmissible value
raises :class:`~modboat_verify.errors.DesignError` naming the parameter, the
value and its admissible range (:func:`admissible_range`).
"""

from __future__ import annotations

import math
import re

from ..errors import DesignError
from ..model.design import TailDesign

__all__ = ["Parameter", "check_parameter", "apply_parameters", "admissible_range", "parameter_value"]

_PI = math.pi
_SIMPLE = {
    "r_p": ("m", "tail", "r_p"),
    "theta_w": ("rad", "tail", "theta_w"),
    "r_t": ("m", "tail", "r_t"),
    "A_max": ("rad", "waveform", "amplitude_max_rad"),
    "margin": ("m", None, None),
    "margin_mm": ("mm", None, None),
}
_TABLE = re.compile(r"^(gamma|alpha)\((\d{1,3})\)$")
_KNOT = re.compile(r"^knots?\[(\d{1,3})\]\.(r|delta)$")


class Parameter(str):
    """A checked parameter name (a ``str``) with its ``unit`` and a ``label`` for plots."""

    unit: str
    kind: str
    index: int | None
    field: str | None

    def __new__(cls, name: str, unit: str, kind: str, index: int | None = None, field: str | None = None):
        obj = super().__new__(cls, name)
        obj.unit, obj.kind, obj.index, obj.field = unit, kind, index, field
        return obj

    def __reduce__(self):
        return (Parameter, (str(self), self.unit, self.kind, self.index, self.field))

    @property
    def label(self) -> str:
        return f"{self} ({self.unit})" if self.unit != "-" else str(self)


def check_parameter(name) -> Parameter:
    """Check a parameter name and return it as a :class:`Parameter`.

    Raises
    ------
    DesignError
        An unknown name (the message lists the known ones).

    Examples
    --------
    >>> p = check_parameter("gamma(2)")
    >>> p, p.unit, p.index
    ('gamma(2)', '-', 2)
    """
    if isinstance(name, Parameter):
        return name
    if not isinstance(name, str):
        raise DesignError(f"parameter={name!r} must be a name such as 'r_p', 'gamma(2)' or 'knot[1].r'")
    s = name.strip()
    if s in _SIMPLE:
        return Parameter(s, _SIMPLE[s][0], "simple")
    m = _TABLE.match(s)
    if m:
        k = int(m.group(2))
        if k < 1:
            raise DesignError(f"parameter {s!r}: the wake position k must be >= 1")
        return Parameter(s, "-", m.group(1), k)
    m = _KNOT.match(s)
    if m:
        return Parameter(f"knot[{int(m.group(1))}].{m.group(2)}", "m" if m.group(2) == "r" else "rad", "knot",
                         int(m.group(1)), m.group(2))
    raise DesignError(f"parameter={name!r} is unknown; use one of {sorted(_SIMPLE)}, gamma(k), alpha(k), "
                      "knot[i].r or knot[i].delta")


def parameter_value(design: TailDesign, margin: float, name) -> float:
    """The current value of a parameter for a design and margin (SI, except ``margin_mm``)."""
    p = check_parameter(name)
    _check_applicable(design, p)
    if p.kind == "simple":
        if p == "margin":
            return float(margin)
        if p == "margin_mm":
            return float(margin) * 1000.0
        if p == "A_max":
            return design.amplitude_max
        return float(getattr(design, str(p)))
    if p.kind in ("gamma", "alpha"):
        table = design.gamma if p.kind == "gamma" else design.alpha
        return table[min(p.index, len(table)) - 1]
    k = design.knots[p.index]
    return k[0] if p.field == "delta" else k[1]


def _check_applicable(design: TailDesign, p: Parameter) -> None:
    if p in ("r_p", "theta_w") and design.profile != "tent":
        raise DesignError(f"parameter {p!r} applies to the tent profile; design {design.name!r} is "
                          f"{design.profile!r} (vary knot[i].r or knot[i].delta instead)")
    if p.kind == "knot":
        if design.profile != "piecewise-linear":
            raise DesignError(f"parameter {p!r} applies to a piecewise-linear profile; design {design.name!r} "
                              "is 'tent' (vary r_p or theta_w instead)")
        if p.index >= len(design.knots):
            raise DesignError(f"parameter {p!r}: the design has knots[0] .. knots[{len(design.knots) - 1}]")
    if p.kind in ("gamma", "alpha"):
        n = len(design.gamma if p.kind == "gamma" else design.alpha)
        if p.index > n + 1:
            raise DesignError(f"parameter {p!r}: the design's {p.kind} table has {n} entries; vary "
                              f"{p.kind}(1) .. {p.kind}({n + 1}) ({p.kind}({n + 1}) extends the table)")


def admissible_range(design: TailDesign, name) -> tuple[float, float, str]:
    """The values a parameter may take with the design's other values held, and why.

    Returns
    -------
    (lo, hi, reason) : float, float, str
        Bounds in the parameter's unit; the text says which are open.

    Examples
    --------
    >>> lo, hi, why = admissible_range(TailDesign.modboat(), "r_p")
    >>> lo, round(hi, 5)
    (0.0, 0.01874)
    """
    p = check_parameter(name)
    _check_applicable(design, p)
    if p == "r_p":
        tw = design.theta_w
        hi = math.inf if tw >= _PI else design.r_t / (_PI / tw - 1.0)
        return 0.0, hi, (f"0 <= r_p < {hi:.6g} m at r_t = {design.r_t:g} m, theta_w = {tw:g} rad (the radius "
                         "opposite the tip, r_t + r_p (1 - pi / theta_w), must stay > 0)")
    if p == "theta_w":
        rp = design.r_p
        lo = 0.0 if rp == 0 else _PI * rp / (design.r_t + rp)
        return lo, _PI, (f"{lo:.6g} < theta_w <= pi rad at r_t = {design.r_t:g} m, r_p = {rp:g} m (the radius "
                         "opposite the tip, r_t + r_p (1 - pi / theta_w), must stay > 0)")
    if p == "r_t":
        if design.profile == "tent":
            lo = max(0.0, design.r_p * (_PI / design.theta_w - 1.0))
            return lo, math.inf, (f"r_t > {lo:.6g} m at r_p = {design.r_p:g} m, theta_w = {design.theta_w:g} rad "
                                  "(the radius opposite the tip must stay > 0)")
        return 0.0, math.inf, "r_t > 0 m (the knots give the outline; r_t sets the lattice pitch 2 r_t)"
    if p == "A_max":
        return design.amplitude_deadzone, _PI, (f"{design.amplitude_deadzone:g} < A_max <= pi rad (above the dead "
                                                "zone amplitude_deadzone_rad)")
    if p == "margin":
        return 0.0, math.inf, "margin >= 0 m"
    if p == "margin_mm":
        return 0.0, math.inf, "margin_mm >= 0 mm"
    if p.kind == "alpha":
        return 0.0, 1.0, f"0 < {p} <= 1 (a thrust proportion)"
    if p.kind == "gamma":
        return 0.0, math.inf, f"{p} > 0"
    if p.field == "r":
        return 0.0, math.inf, f"{p} > 0 m (the outline radius must be positive everywhere)"
    ks = design.knots
    lo = ks[p.index - 1][0] if p.index > 0 else -_PI
    hi = ks[p.index + 1][0] if p.index + 1 < len(ks) else _PI
    return lo, hi, (f"{lo:.6g} < {p} < {hi:.6g} rad (between its neighbours; knots increase in delta over "
                    "[-pi, pi])")


def _check_value(p: Parameter, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise DesignError(f"{p}={value!r} must be a finite number ({p.unit})")
    return float(value)


def apply_parameters(design: TailDesign, margin: float, values: dict) -> tuple[TailDesign, float]:
    """A design and margin with some parameters set, re-validated.

    Parameters
    ----------
    design : TailDesign
    margin : float, m
    values : dict
        Parameter name -> value (SI; ``margin_mm`` in mm).

    Returns
    -------
    (TailDesign, float)
        The changed design and the margin (m).

    Raises
    ------
    DesignError
        An unknown parameter, or a value outside its admissible range (the
        message names the parameter, the value and the range).

    Examples
    --------
    >>> d, m = apply_parameters(TailDesign.modboat(), 0.0, {"r_p": 0.012, "gamma(2)": 1.6})
    >>> d.r_p, d.gamma
    (0.012, (1.0, 1.6, 1.07))
    """
    if not isinstance(values, dict):
        raise DesignError(f"values={values!r} must be a dict of parameter names to numbers")
    checked = []
    for name, value in values.items():
        p = check_parameter(name)
        _check_applicable(design, p)
        checked.append((p, _check_value(p, value)))
    sections = design.to_sections()
    tail = dict(sections["tail"])
    wave = dict(sections["waveform"])
    wake = {"alpha": list(design.alpha), "gamma": list(design.gamma)}
    knots = [list(k) for k in design.knots]
    changed = set()
    for p, v in checked:
        if p in ("margin", "margin_mm"):
            m = v / 1000.0 if p == "margin_mm" else v
            if not m >= 0:
                raise DesignError(f"{p}={v!r} is not admissible: {admissible_range(design, p)[2]}")
            margin = m
        elif p == "A_max":
            wave["amplitude_max_rad"] = v
            changed.add("waveform")
        elif p.kind == "simple":
            tail[str(p)] = v
            changed.add("tail")
        elif p.kind in ("gamma", "alpha"):
            t = wake[p.kind]
            if p.index == len(t) + 1:
                t.append(v)
            else:
                t[p.index - 1] = v
            changed.add("wake")
        else:
            knots[p.index][0 if p.field == "delta" else 1] = v
            changed.add("tail")
    if "tail" in changed and design.profile != "tent":
        tail["knots"] = knots
    changes = {}
    if "tail" in changed:
        changes["tail"] = tail
    if "waveform" in changed:
        changes["waveform"] = wave
    if "wake" in changed:
        changes["wake"] = wake
    if not changes:
        return design, margin
    try:
        return design.replace(**changes), margin
    except DesignError as exc:
        ranges = "; ".join(f"{p}={v!r}: admissible {admissible_range(design, p)[2]}" for p, v in checked
                           if p not in ("margin", "margin_mm"))
        raise DesignError(f"{exc} ({ranges})") from None
