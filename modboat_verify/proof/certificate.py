"""The certificate: what certify returns, its JSON form and its text summary."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import TYPE_CHECKING

import numpy as np

from .._version import __version__
from ..kernel.clearance import kernel_error_bound
from ..model.design import TailDesign

if TYPE_CHECKING:  # annotations only
    from .results import ObligationResult

__all__ = ['Certificate', 'SCHEMA_VERSION', 'format_summary', 'certificate_schema']

SCHEMA_VERSION = "modboat-verify.certificate/1"


def certificate_schema() -> dict:
    """The JSON Schema (draft 2020-12) of a certificate, as shipped with the package.

    The same file is ``proofs/certificate.schema.json`` in the source tree;
    ``proofs/schema.md`` describes each field in words.

    Examples
    --------
    >>> certificate_schema()["properties"]["schema"]["const"]
    'modboat-verify.certificate/1'
    """
    import json
    from importlib import resources

    text = resources.files("modboat_verify").joinpath("data", "certificate.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


# ---------------------------------------------------------------------- certificate
@dataclasses.dataclass(frozen=True)
class Certificate:
    """The outcome of :func:`certify`.

    Attributes
    ----------
    verdict : {"safe", "unsafe"}
        ``safe`` when every safety obligation (H, V, A, B, D, X) holds and the
        sweep found no contact under the declared motor model.
    design : TailDesign
    margin_m : float
    transition : str
    obligations : tuple of ObligationResult
    findings : tuple of Finding
    configurations : dict
        ``by_size``, ``certified``, ``worst`` per pair kind, ``named`` rows.
    gamma_max : dict
        ``uncapped`` and ``capped`` (None: no contact up to the search limit).
    timings_s : dict
    tolerances : dict or None
        ``start_skew_s`` and ``clock_offset_s``, each with ``safe_up_to``,
        ``unsafe_at`` and ``binding`` (s; docs/certify.md).
    """

    verdict: str
    design: TailDesign
    margin_m: float
    transition: str
    obligations: tuple
    findings: tuple
    configurations: dict
    gamma_max: dict
    rigour: dict
    timings_s: dict
    hints: tuple = ()
    #: the timing tolerances (:func:`~modboat_verify.proof.tolerances.timing_tolerances`), None without a slew rate
    tolerances: dict | None = None

    @property
    def safe(self) -> bool:
        return self.verdict == "safe"

    @property
    def motor_model_source(self) -> str:
        """How the motor model of the verdict was chosen: ``declared``, ``assumed`` or ``given``."""
        d = self.design
        if d.motor_model is None:
            return "assumed" if self.transition == d.assumed_motor_model else "given"
        return "declared" if self.transition == d.motor_model else "given"

    @property
    def x_by_model(self) -> dict:
        """Claim X under every motor model: ``{model: {holds, lower_bound_m, least_found_m, pair, region, witness_rad}}``."""
        try:
            models = self.obligation("X").details.get("models", {})
        except KeyError:
            return {}
        return {m: {k: v for k, v in r.items() if k != "cases"} for m, r in models.items()}

    def obligation(self, oid: str) -> ObligationResult:
        """The :class:`~modboat_verify.obligations.ObligationResult` with this id."""
        for o in self.obligations:
            if o.id == oid:
                return o
        raise KeyError(f"no obligation {oid!r}; have {[o.id for o in self.obligations]}")

    def to_dict(self, *, timings: bool = True) -> dict:
        """JSON-ready certificate in the versioned schema of ``proofs/schema.md``.

        Parameters
        ----------
        timings : bool
            Include wall-clock timings (leave them out to compare certificates).
        """
        out = {
            "schema": SCHEMA_VERSION,
            "tool_version": __version__,
            "verdict": self.verdict,
            "design": self.design.to_dict(),
            "margin_m": self.margin_m,
            "transition": self.transition,
            "transition_source": self.motor_model_source,
            "x_by_model": self.x_by_model,
            "gamma_max": self.gamma_max,
            "rigour": self.rigour,
            "obligations": [o.to_dict(timings=timings) for o in self.obligations],
            "findings": [f.to_dict() for f in self.findings],
            "configurations": self.configurations,
            "hints": list(self.hints),
        }
        if self.tolerances is not None:
            tol = dict(self.tolerances)
            if not timings:
                tol.pop("seconds", None)
            out["tolerances"] = tol
        if timings:
            out["timings_s"] = {k: round(v, 3) for k, v in self.timings_s.items()}
        return _jsonable(out)

    def to_json(self, *, timings: bool = True, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(timings=timings), indent=indent, allow_nan=False)

    def summary(self) -> str:
        """A readable plain-text certificate (lengths in mm, angles in rad)."""
        return format_summary(self)


def _jsonable(obj):
    """Replace non-finite floats by strings / None and numpy scalars by Python ones, recursively."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    return obj


def _mm(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, str):
        return v
    return f"{v * 1000:.3f} mm"


_SOURCE = {"declared": "declared by the design file", "assumed": "assumed: the design declares no motor model",
           "given": "given on the command line; the design declares otherwise"}


def format_summary(cert: Certificate) -> str:
    """Plain-text rendering of a certificate (what ``modboat-verify certify`` prints)."""
    d = cert.design
    lines = [
        f"modboat-verify {__version__} certificate for design {d.name!r} (sha256 {d.content_hash()[:12]})",
        f"verdict: {cert.verdict.upper()} with {d.motor_summary(cert.transition)} motors at cycle changes "
        f"({_SOURCE[cert.motor_model_source]})   margin {cert.margin_m * 1000:g} mm",
        f"rigour: Lipschitz {d.r_max * 1000:.1f} mm/rad per angle, kernel error <= "
        f"{kernel_error_bound(d) * 1e6:.3f} um; region checks are proofs over the continuum, the configuration "
        "sweep is sampled",
        "",
        "obligations:",
    ]
    for o in cert.obligations:
        tag = "holds" if o.holds else ("FAILS" if o.safety else "fails (finding)")
        how = "proof" if o.proven else "sampled"
        extra = ""
        if o.min_clearance_m is not None:
            extra = f"  min clearance {_mm(o.min_clearance_m)} (certified lower bound)"
            if o.witness:
                extra += f" at ({o.witness['phi_a_rad']:.3f}, {o.witness['phi_b_rad']:.3f}) rad"
        if o.id == "B":
            g = cert.gamma_max
            from .gamma import gamma_max_text

            cap = gamma_max_text(g["capped"], g.get("capped_bracket"))
            unc = gamma_max_text(g["uncapped"], g.get("uncapped_bracket"))
            extra = (f"  gamma_max uncapped {unc}, capped {cap} (+-{g['precision']:g}); largest ratio in use "
                     f"{o.details['largest_ratio_in_use']:.4f}; paper ~1.9")
        if o.id == "A":
            extra = f"  {o.details['allocations_checked']} allocations, bitwise per column"
        lines.append(f"  {o.id}  {tag:<16} [{how}]{extra}")
        if o.id == "X":
            for m, r in cert.x_by_model.items():
                mark = " (verdict)" if m == cert.transition else ""
                lines.append(f"       {m + mark:<26} {'holds' if r['holds'] else 'FAILS':<6} "
                             f"min clearance {_mm(r['lower_bound_m'])} ({r['pair']})")
    lines += tolerance_lines(cert.tolerances)
    conf = cert.configurations
    lines += ["", f"configurations: {conf['certified']} swept ({conf['commands']} commands, sampled), "
                  f"{conf['one_column']} one-column skipped; by size: "
                  + ", ".join(f"{v} of {k} boats" for k, v in conf["by_size"].items())]
    for kind, w in conf["worst"].items():
        if w is None:
            continue
        lines.append(
            f"  {kind:<15} least clearance cycle {_mm(w['cycle']['least_found_m'])} ({w['cycle']['configuration']}), "
            f"jump {_mm(w['jump']['least_found_m'])} ({w['jump']['configuration']})"
        )
    if cert.findings:
        lines += ["", f"findings ({len(cert.findings)}):"]
        for f in cert.findings:
            lines.append(f"  [{f.id}] {f.message}")
    lines += _hint_lines(cert)
    lines.append("")
    lines.append("timings: " + ", ".join(f"{k} {v:.1f} s" for k, v in cert.timings_s.items()))
    return "\n".join(lines)


def _hint_lines(cert: Certificate) -> list[str]:
    """The hints section of the text summary (empty when nothing fails or runs close)."""
    if not cert.hints:
        return []
    tol = [f"  {m}" for m in (cert.tolerances or {}).get("hints", [])]
    return ["", f"hints ({len(cert.hints)}): what to change, checked with the same rigorous checker"] + \
        [f"  {h['message']}" for h in cert.hints] + tol


def _ms(v) -> str:
    return "n/a" if v is None else f"{v * 1e3:.1f} ms"


def tolerance_lines(tol: dict | None, *, bullet: str = "  ") -> list[str]:
    """The timing tolerances in words (text summary and Markdown report); empty without them."""
    if not tol:
        return []
    out = ["", f"timing tolerances ({tol['model']}, slew {tol['slew_rate_rad_per_s']:.2f} rad/s; bisection to "
               f"{tol['precision_s'] * 1e3:g} ms whose safe end is a proof):"]
    for key, what, held in (("start_skew_s", "start skew   X holds", "clock offset"),
                            ("clock_offset_s", "clock offset H, V, D, X hold", "start skew")):
        t = tol[key]
        other = t["clock_offset_s"] if key == "start_skew_s" else t["start_skew_s"]
        dec = tol["declared"][key]
        line = (f"{bullet}{what} up to {_ms(t['safe_up_to'])}"
                + (f" at periods >= {tol['period_min_s']:g} s" if key == "clock_offset_s" else "")
                + f" ({held} {_ms(other)}); declared {_ms(dec)}: "
                + ("within" if t["declared_within"] else "NOT within"))
        b = t.get("binding")
        if t["unsafe_at"] is None:
            line += f"; no contact up to the search limit {_ms(t['search_up_to'])}"
        elif b:
            line += (f"; not provable at {_ms(t['unsafe_at'])}: {b['case']}, {b['region']}, clearance "
                     f"{b['witness_clearance_m'] * 1e3:.3f} mm at ({b['witness_rad'][0]:.3f}, "
                     f"{b['witness_rad'][1]:.3f}) rad")
        out.append(line)
    return out
