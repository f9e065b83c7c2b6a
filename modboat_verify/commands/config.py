"""``modboat-verify config FILE_OR_NAME``: print a configuration's model (docs/conventions.md §2, §4)."""

from __future__ import annotations

import json
import math

__all__ = ["register", "run", "describe"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "config",
        help="print a configuration: cells, COM, mass, inertia, drag, columns, wake chain, allocation",
        description=(
            "Print a lattice configuration's model: ids and cells, COM frame positions, mass, inertia, widths, "
            "drag by projection (flagged when extrapolated), columns, wake k and gamma chain, and optionally the "
            "allocation of a wrench. FILE_OR_NAME is a docs/conventions.md §2 text file or an embedded name (e.g. L, parallel-3)."
        ),
    )
    p.add_argument("config", metavar="FILE_OR_NAME")
    p.add_argument("--design", metavar="D", help="design file (TOML); default the paper's Modboat")
    p.add_argument(
        "--wrench",
        nargs=2,
        type=float,
        metavar=("F", "TAU"),
        help="allocate surge force F (N) and yaw torque TAU (N m)",
    )
    p.add_argument("--wake-rule", choices=("amplitude", "thrust", "none"), default="amplitude")
    p.add_argument("--wake-direction", choices=("forward", "travel"), default="forward")
    p.add_argument("--json", action="store_true", help="print JSON (SI units, unit in every key)")
    p.set_defaults(func=run)


def describe(lattice, design, wrench=None, *, wake_rule="amplitude", wake_direction="forward") -> dict:
    """The JSON-ready model of a configuration (SI units; the key names carry them)."""
    from ..model.allocation import allocate, check_wrench, drag_coefficients

    drag = drag_coefficients(lattice, design)
    boats = []
    for i, bid in enumerate(lattice.ids):
        k = lattice.k[i]
        a_k = design.alpha_of(k)
        a_prev = design.alpha_of(k - 1) if k > 1 else None
        boats.append(
            {
                "id": bid,
                "cell": [int(v) for v in lattice.cells[i]],
                "x_m": float(lattice.x[i]),
                "y_m": float(lattice.y[i]),
                "k": k,
                "k_rear": lattice.k_rear[i],
                "alpha": a_k,
                "gamma_table": design.gamma_of(k),
                "gamma_from_alpha": (a_prev / a_k) if a_prev is not None else 1.0,
            }
        )
    out = {
        "name": lattice.name,
        "ascii": lattice.to_ascii(),
        "design": design.name,
        "n_boats": lattice.n,
        "pitch_m": lattice.pitch,
        "mass_kg": lattice.mass,
        "inertia_kg_m2": lattice.inertia,
        "width_x": lattice.width_x,
        "width_y": lattice.width_y,
        "drag": drag.to_dict(),
        "columns": [list(c) for c in lattice.columns],
        "pairs": [list(p) for p in lattice.pairs()],
        "controllable": lattice.controllable,
        "boats": boats,
    }
    if wrench is not None:
        from ..model.controller import amplitudes_for_forces

        w = check_wrench(wrench)
        f = allocate(lattice, w)
        phi0, amp = amplitudes_for_forces(
            lattice, design, f, wake_rule=wake_rule, wake_direction=wake_direction
        )
        out["allocation"] = {
            "wrench": {"surge_n": float(w[0]), "yaw_n_m": float(w[1])},
            "wake_rule": wake_rule,
            "wake_direction": wake_direction,
            "boats": [
                {"id": bid, "force_n": float(f[i]), "phi0_rad": float(phi0[i]), "amplitude_rad": float(amp[i])}
                for i, bid in enumerate(lattice.ids)
            ],
        }
    return out


def _text(d: dict) -> str:
    lines = [f"configuration {d['name'] or '(unnamed)'}  (design {d['design']}, {d['n_boats']} boats)"]
    lines += ["  " + row for row in d["ascii"].splitlines()]
    lines.append(f"pitch 2 r_t     {d['pitch_m'] * 1e3:.1f} mm")
    lines.append(f"mass            {d['mass_kg']:.3f} kg")
    lines.append(f"inertia (COM)   {d['inertia_kg_m2'] * 1e3:.3f} g m^2")
    lines.append(f"widths          width_x {d['width_x']} boats, width_y {d['width_y']} boats")
    dr = d["drag"]
    flag_l = "  EXTRAPOLATED beyond the table" if dr["c_l_extrapolated"] else ""
    flag_r = "  EXTRAPOLATED beyond the table" if dr["c_r_extrapolated"] else ""
    lines.append(f"C_L             {dr['c_l_kg_per_m']:.4g} kg/m at width {dr['width_l']} boats{flag_l}")
    lines.append(f"C_R             {dr['c_r_kg_m2'] * 1e3:.4g} g m^2 at width {dr['width_r']} boats{flag_r}")
    lines.append("columns (front to rear): " + "  ".join("[" + " ".join(map(str, c)) + "]" for c in d["columns"]))
    if not d["controllable"]:
        lines.append("controllable    no: one column wide, no yaw torque can be allocated")
    lines.append("COM at the origin of S; per boat (x, y in mm in S):")
    lines.append("   id  cell      x mm      y mm   k  k_rear  alpha  gamma(table)  alpha(k-1)/alpha(k)")
    for b in d["boats"]:
        lines.append(
            f"  {b['id']:>3}  ({b['cell'][0]},{b['cell'][1]})  {b['x_m'] * 1e3:8.1f}  {b['y_m'] * 1e3:8.1f}  "
            f"{b['k']:>2}  {b['k_rear']:>6}  {b['alpha']:5.2f}  {b['gamma_table']:12.2f}  {b['gamma_from_alpha']:19.3f}"
        )
    if "allocation" in d:
        al = d["allocation"]
        w = al["wrench"]
        lines.append(
            f"allocation of F = {w['surge_n']:g} N, tau = {w['yaw_n_m']:g} N m "
            f"(wake rule {al['wake_rule']}, wake direction {al['wake_direction']}):"
        )
        lines.append("   id     force mN   phi0 rad  amplitude rad")
        for b in al["boats"]:
            phi = "pi" if b["phi0_rad"] == math.pi else "0"
            lines.append(f"  {b['id']:>3}  {b['force_n'] * 1e3:11.4f}  {phi:>9}  {b['amplitude_rad']:13.4f}")
    return "\n".join(lines)


def run(args) -> int:
    from ..model.design import TailDesign
    from ..model.lattice import Lattice

    design = TailDesign.from_toml(args.design) if args.design else TailDesign.modboat()
    lattice = Lattice.from_file(args.config, design=design)
    d = describe(lattice, design, args.wrench, wake_rule=args.wake_rule, wake_direction=args.wake_direction)
    if args.json:
        print(json.dumps(d, indent=2, allow_nan=False))
    else:
        print(_text(d))
    return 0
