"""Public Hypothesis strategies for modboat-verify's values, for the suite's and users' tests.

>>> from hypothesis import given
>>> from modboat_verify.testing.strategies import lattices, wrenches
>>> @given(lattices(min_columns=2).flatmap(lambda lat: wrenches(lat).map(lambda w: (lat, w))))
... def test_something(lat_and_wrench): ...

Strategies are plural nouns with keyword arguments; every one shrinks toward
small, simple values (few boats, a straight row, zero-ish wrenches), and its
repr reads as the call that made it (``lattices(max_boats=6)``).  Importing
this module needs ``hypothesis`` (a test dependency) and registers the
package's types with Hypothesis, so that ``st.from_type(TailDesign)``,
``st.from_type(Lattice)`` and ``st.from_type(CycleCommand)`` draw valid values
(the pytest plugin imports it for you).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from ..model.command import BoatCommand, CycleCommand
from ..model.design import TailDesign
from ..model.general import GeneralBoatCommand, GeneralCommand
from ..model.lattice import Lattice

__all__ = [
    'lattices', 'wrenches', 'designs', 'commands', 'cycle_commands', 'general_commands', 'setpoints',
    'MALFORMATIONS', 'register_type_strategies',
]


def _reads_as_call(build):
    """Give a strategy function's result the repr of its call, as Hypothesis's own strategies have.

    The arguments are checked at once (``build`` runs eagerly, so a bad
    argument raises ``InvalidArgument`` at the call, not at the first draw).
    """
    try:
        from hypothesis.strategies._internal.lazy import LazyStrategy
    except ImportError:  # pragma: no cover - a Hypothesis without it: plain reprs
        return build

    @functools.wraps(build)
    def strategy(*args, **kwargs):
        build(*args, **kwargs)
        return LazyStrategy(build, args, kwargs)

    return strategy


def _check_int(name: str, v, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise InvalidArgument(f"{name}={v!r} must be an integer >= {lo}")
    return v


@_reads_as_call
def lattices(min_boats: int = 1, max_boats: int = 8, min_columns: int = 1, *, design=None) -> st.SearchStrategy:
    """Random 4-connected configurations (fixed polyominoes) of ``min_boats..max_boats`` boats.

    Parameters
    ----------
    min_boats, max_boats : int
    min_columns : int
        Lattices narrower than this (``width_x < min_columns``) are not drawn;
        use 2 for anything that needs control.
    design : TailDesign, optional
        Passed to :class:`Lattice` (pitch, mass, inertia); default the paper's.

    Notes
    -----
    A lattice grows cell by cell from ``(0, 0)``, each new cell chosen from
    the sorted frontier with the rightward (+x) neighbours first, so it
    shrinks toward fewer boats and toward a single row (``parallel-N``),
    which is wide enough for any ``min_columns <= N``.
    """
    _check_int("min_boats", min_boats, 1)
    _check_int("max_boats", max_boats, 1)
    _check_int("min_columns", min_columns, 1)
    if max_boats < min_boats:
        raise InvalidArgument(f"max_boats={max_boats!r} must be >= min_boats={min_boats!r}")
    if min_columns > max_boats:
        raise InvalidArgument(f"min_columns={min_columns!r} cannot exceed max_boats={max_boats!r}")
    lo = max(min_boats, min_columns)

    @st.composite
    def _lattice(draw):
        n = draw(st.integers(lo, max_boats))
        cells = [(0, 0)]
        occupied = {(0, 0)}
        while len(cells) < n:
            frontier = set()
            for c, r in cells:
                for nb in ((c + 1, r), (c, r - 1), (c, r + 1), (c - 1, r)):
                    if nb not in occupied:
                        frontier.add(nb)
            # Rightmost first, then front to rear: index 0 extends a straight row.
            order = sorted(frontier, key=lambda cr: (-cr[0], -cr[1]))
            pick = order[draw(st.integers(0, len(order) - 1))]
            cells.append(pick)
            occupied.add(pick)
        lat = Lattice.from_cells(cells, design=design)
        return lat

    strat = _lattice()
    if min_columns > 1:
        strat = strat.filter(lambda lat: lat.width_x >= min_columns)
    return strat


def _force_limits(lattice: Lattice, design) -> np.ndarray:
    """Per boat, the |force| (N) at which the paper's wake rule reaches A_max (floor 0)."""
    alpha = np.array([design.alpha_of(int(k)) for k in lattice.k])
    lim = design.thrust_slope * (design.amplitude_max * alpha - design.amplitude_deadzone)
    return np.maximum(lim, 0.0)


@_reads_as_call
def wrenches(lattice: Lattice | None = None, *, adversarial: bool = True, design=None) -> st.SearchStrategy:
    """Wrenches ``(F surge N, tau yaw N m)`` as float arrays of shape (2,).

    Parameters
    ----------
    lattice : Lattice, optional
        Scales the random wrenches to the lattice's actuator range and enables
        the column-zeroing and actuator-limit wrenches.
    adversarial : bool
        Mix in the hard cases: zero and signed-zero wrenches, pure surge and
        pure yaw, subnormal magnitudes, wrenches that make a chosen column's
        force vanish (computed naively, so rounding leaves it at ``~ +-1e-18``:
        the case in which a general matrix product splits a column's signs),
        and wrenches scaled so that the most loaded boat sits exactly at, just
        below and just above the amplitude cap ``A_max``.
    design : TailDesign, optional
        Actuator limits (thrust map, ``A_max``, ``alpha``); default the paper's.
    """
    if design is None:
        from ..model.design import TailDesign

        design = TailDesign.modboat()
    f_max = design.thrust_slope * (design.amplitude_max - design.amplitude_deadzone)  # N per boat
    if lattice is not None:
        n = lattice.n
        arm = float(np.sum(np.abs(lattice.x))) or lattice.pitch
        f_range, t_range = 1.5 * n * f_max, 1.5 * arm * f_max
    else:
        f_range, t_range = 8 * 1.5 * f_max, 8 * 0.6 * f_max
    finite = {"allow_nan": False, "allow_infinity": False}
    random = st.tuples(
        st.floats(-f_range, f_range, **finite), st.floats(-t_range, t_range, **finite)
    ).map(lambda t: np.array(t, dtype=float))
    if not adversarial:
        return random

    specials = st.sampled_from(
        [
            (0.0, 0.0),
            (-0.0, 0.0),
            (0.0, -0.0),
            (f_max, 0.0),
            (-f_max, 0.0),
            (0.0, f_max * 0.1),
            (0.0, -f_max * 0.1),
            (5e-324, 0.0),
            (0.0, -5e-324),
            (5e-324, 5e-324),
        ]
    ).map(lambda t: np.array(t, dtype=float))
    options = [random, specials]

    if lattice is not None and lattice.width_x >= 2:
        x = [float(v) for v in lattice.x]
        n_f = float(lattice.n)
        # Naive sums on purpose: the rounding of a user's own wrench arithmetic, not fsum's.
        sx = sum(x)
        sxx = sum(v * v for v in x)
        col_x = sorted({v for v in x})

        @st.composite
        def _zero_column(draw):
            xc = draw(st.sampled_from(col_x))
            c = draw(st.floats(1e-6, 1.0, **finite)) * draw(st.sampled_from([1.0, -1.0]))
            c *= f_max / lattice.pitch
            a = -c * xc
            return np.array([n_f * a + sx * c, sx * a + sxx * c], dtype=float)

        lim = _force_limits(lattice, design)

        @st.composite
        def _at_limit(draw):
            from ..model.allocation import allocate

            ang = draw(st.floats(0.0, 2.0 * math.pi, **finite))
            direction = np.array([math.cos(ang) * f_range, math.sin(ang) * t_range])
            f = np.abs(allocate(lattice, direction))
            ratio = np.full(f.shape, np.inf)
            np.divide(lim, f, out=ratio, where=f > 0)
            s = float(np.min(ratio))
            if not math.isfinite(s):
                s = 1.0
            factor = draw(st.sampled_from([1.0, 1.0 - 1e-12, 1.0 + 1e-12, 0.5, 2.0, 10.0]))
            return direction * (s * factor)

        options += [_zero_column(), _at_limit()]
    return st.one_of(*options)


# ---------------------------------------------------------------------- designs
_SQRT2 = math.sqrt(2.0)


def _paper():
    from ..model.design import TailDesign

    return TailDesign.modboat()


@_reads_as_call
def designs(
    *,
    profiles=("tent", "piecewise-linear"),
    near_boundary: bool = True,
    max_knots: int = 8,
) -> st.SearchStrategy:
    """Valid tail designs (:class:`~modboat_verify.model.design.TailDesign`), many near the safety boundary.

    Parameters
    ----------
    profiles : sequence of {"tent", "piecewise-linear"}
        Which outline families to draw.
    near_boundary : bool
        Mix in outlines whose largest radius ``r_max`` sits just below, at or
        just above ``sqrt(2) r_t`` (where the diagonal bound of claim D stops
        settling diagonal pairs) and tents whose tip is broad or sharp enough
        to move ``gamma_max`` (claim B) toward the paper's ``gamma`` values.
    max_knots : int
        Most knots of a piecewise-linear outline (>= 2).

    Returns
    -------
    SearchStrategy of TailDesign
        Every value passes the design validation; only the ``[tail]`` section
        differs from the paper's design.  Shrinks toward the paper's design
        (the first value of every branch), then toward fewer knots.

    Examples
    --------
    >>> from hypothesis import given
    >>> @given(designs(profiles=("tent",)))
    ... def test_positive_radius(d):
    ...     assert d.r_min > 0
    >>> test_positive_radius()
    """
    profiles = tuple(profiles)
    if not profiles or any(p not in ("tent", "piecewise-linear") for p in profiles):
        raise InvalidArgument(f"profiles={profiles!r} must name 'tent' and/or 'piecewise-linear'")
    _check_int("max_knots", max_knots, 2)
    finite = {"allow_nan": False, "allow_infinity": False}
    # Relative offsets from a boundary: exactly on it, a hair either side, and a few percent.
    near = st.sampled_from([0.0, -1e-6, 1e-6, -1e-3, 1e-3, -0.02, 0.02, -0.1, 0.1])

    @st.composite
    def _tent(draw):
        from ..model.design import TailDesign

        paper = _paper()
        if draw(st.booleans()):  # False first: shrinks to the paper's tail
            r_t = paper.r_t * draw(st.floats(0.6, 1.4, **finite))
        else:
            r_t = paper.r_t
        theta_w = draw(st.one_of(st.just(paper.theta_w), st.floats(0.15, math.pi, **finite)))
        # r_back = r_t + r_p (1 - pi/theta_w) > 0 bounds r_p (no bound for theta_w = pi).
        slope = math.pi / theta_w - 1.0
        rp_cap = 0.9 * r_t / slope if slope > 0 else 0.8 * r_t
        rp_cap = min(rp_cap, 0.8 * r_t)
        choices = [st.just(min(paper.r_p * r_t / paper.r_t, rp_cap)), st.floats(0.0, rp_cap, **finite)]
        if near_boundary:
            diag = (_SQRT2 - 1.0) * r_t  # r_max = sqrt(2) r_t: the diagonal bound is exactly 0
            choices.append(near.map(lambda e: diag * (1.0 + e)).filter(lambda v: 0.0 <= v <= rp_cap))
        r_p = draw(st.one_of(*choices))
        return TailDesign.from_dict(
            {"tail": {"profile": "tent", "r_t": r_t, "r_p": r_p, "theta_w": theta_w}}, name="fuzz-tent"
        )

    @st.composite
    def _piecewise(draw):
        from ..model.design import TailDesign

        r_t = _paper().r_t
        n = draw(st.integers(2, max_knots))
        # Knots strictly inside (-pi, pi), at least 1 mrad apart (the outline repeats periodically).
        raw = draw(st.lists(st.floats(-math.pi + 1e-3, math.pi - 1e-3, **finite), min_size=n, max_size=n))
        deltas = sorted(raw)
        kept = [deltas[0]]
        for d in deltas[1:]:
            if d - kept[-1] >= 1e-3:
                kept.append(d)
        if len(kept) < 2 or (kept[0] + 2 * math.pi) - kept[-1] < 1e-3:
            kept = [-math.pi / 2, 0.0] if len(kept) < 2 else kept[:1] + [kept[0] + 1.0]
        radii = [r_t * draw(st.floats(0.3, 1.35, **finite)) for _ in kept]
        if near_boundary and draw(st.booleans()):
            target = _SQRT2 * r_t * (1.0 + draw(near))
            scale = target / max(radii)
            radii = [r * scale for r in radii]
        knots = [(float(d), float(r)) for d, r in zip(kept, radii)]
        return TailDesign.piecewise_linear(knots, r_t=r_t, name="fuzz-piecewise")

    branches = [st.just(_paper())]
    if "tent" in profiles:
        branches.append(_tent())
    if "piecewise-linear" in profiles:
        branches.append(_piecewise())
    if "tent" not in profiles:
        branches = branches[1:]
    return st.one_of(*branches)


# ---------------------------------------------------------------------- commands
#: Ways :func:`commands` breaks a command; each value violates exactly one rule of docs/conventions.md §6.
MALFORMATIONS = (
    "missing-boat",
    "unknown-boat",
    "duplicate-id",
    "phi0-not-0-or-pi",
    "phi0-not-finite",
    "amplitude-negative",
    "amplitude-above-max",
    "amplitude-not-finite",
    "wrong-type",
    "bad-period",
    "missing-field",
    "unknown-field",
    "not-an-object",
)


@_reads_as_call
def commands(lattice: Lattice, *, valid: bool | None = None, design=None) -> st.SearchStrategy:
    """One cycle's command for ``lattice`` in its JSON-ready form, well-formed or malformed.

    Parameters
    ----------
    lattice : Lattice
        The boats the command addresses.
    valid : bool or None
        True: only commands that
        ``CycleCommand.from_dict(d, design=design, lattice=lattice)`` accepts
        (not necessarily *safe* ones: that is the guard's question).
        False: only commands it must reject, each broken in exactly one way
        (see :data:`MALFORMATIONS`: missing, unknown or duplicated boats,
        NaN/inf, wrong types, ``phi0`` not in {0, pi}, amplitude outside
        ``[0, A_max]``, a bad period, missing or unknown fields).
        None: both.
    design : TailDesign, optional
        ``A_max``, the dead zone, the period and the wake tables; default the paper's.

    Returns
    -------
    SearchStrategy of dict
        ``{"period_s": ..., "boats": [{"id", "phi0", "amplitude"}, ...]}`` (or
        a deliberately broken variant).  Well-formed commands mix independent
        random boats with controller-like ones (one centreline per column,
        rear amplitudes scaled by a wake factor near ``gamma_max``), and the
        amplitudes 0, ``A_dz`` and ``A_max`` exactly.  Shrinks toward all
        boats forward at amplitude 0.

    Examples
    --------
    >>> from hypothesis import given
    >>> from modboat_verify import CycleCommand, CommandError, TailDesign
    >>> lat, paper = Lattice.from_file("L"), TailDesign.modboat()
    >>> @given(commands(lat, valid=False))
    ... def test_rejected(d):
    ...     try:
    ...         CycleCommand.from_dict(d, design=paper, lattice=lat)
    ...     except CommandError:
    ...         return
    ...     raise AssertionError(d)
    >>> test_rejected()
    """
    if not isinstance(lattice, Lattice):
        raise InvalidArgument(f"lattice={lattice!r} must be a Lattice")
    if valid not in (None, True, False):
        raise InvalidArgument(f"valid={valid!r} must be True, False or None")
    if design is None:
        design = _paper()
    a_max = design.amplitude_max
    finite = {"allow_nan": False, "allow_infinity": False}
    ids = list(lattice.ids)
    amp = st.one_of(
        st.just(0.0),
        st.sampled_from([design.amplitude_deadzone, a_max, math.nextafter(a_max, 0.0)]),
        st.floats(0.0, a_max, **finite),
    )
    phi0 = st.sampled_from([0.0, math.pi])

    @st.composite
    def _random(draw):
        boats = [{"id": b, "phi0": draw(phi0), "amplitude": draw(amp)} for b in ids]
        return boats

    col_of = {}
    for ci, col in enumerate(lattice.columns):
        for b in col:
            col_of[b] = ci
    k_of = dict(zip(ids, lattice.k))

    @st.composite
    def _columns(draw):
        gamma = draw(st.one_of(st.just(1.0), st.floats(1.0, 2.6, **finite)))
        heads = [(draw(phi0), draw(amp)) for _ in lattice.columns]
        boats = []
        for b in ids:
            p, a = heads[col_of[b]]
            boats.append({"id": b, "phi0": p, "amplitude": min(a * gamma ** (k_of[b] - 1), a_max)})
        return boats

    @st.composite
    def _valid(draw):
        boats = draw(st.one_of(_random(), _columns()))
        if draw(st.booleans()):
            boats = draw(st.permutations(boats))
        period = draw(st.one_of(st.just(design.period_s),
                                st.sampled_from([design.period_min_s, design.period_max_s]),
                                st.floats(design.period_min_s, design.period_max_s, **finite)))
        return {"period_s": period, "boats": [dict(b) for b in boats]}

    bad_number = st.sampled_from(["1.0", None, True, [1.0], {"v": 1.0}])

    @st.composite
    def _malformed(draw):
        d = draw(_valid())
        boats = d["boats"]
        how = draw(st.sampled_from(MALFORMATIONS))
        i = draw(st.integers(0, len(boats) - 1))
        if how == "missing-boat":
            del boats[i]
        elif how == "unknown-boat":
            boats.append({"id": max(ids) + draw(st.integers(1, 5)), "phi0": 0.0, "amplitude": 0.0})
        elif how == "duplicate-id":
            boats.append(dict(boats[i]))
        elif how == "phi0-not-0-or-pi":
            boats[i]["phi0"] = draw(
                st.one_of(
                    st.sampled_from([math.pi / 2, -math.pi / 2, 1e-6, math.pi - 1e-6, 2 * math.pi]),
                    st.floats(1e-6, math.pi - 1e-6, **finite),
                )
            )
        elif how == "phi0-not-finite":
            boats[i]["phi0"] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        elif how == "amplitude-negative":
            boats[i]["amplitude"] = draw(st.one_of(st.sampled_from([-1e-12, -5e-324, -1.0]), st.floats(-10, -1e-9)))
        elif how == "amplitude-above-max":
            boats[i]["amplitude"] = draw(
                st.one_of(st.sampled_from([math.nextafter(a_max, math.inf), math.pi, 1e9]), st.floats(a_max * 1.0001, 100.0))
            )
        elif how == "amplitude-not-finite":
            boats[i]["amplitude"] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        elif how == "wrong-type":
            field = draw(st.sampled_from(["id", "phi0", "amplitude"]))
            boats[i][field] = draw(bad_number) if field != "id" else draw(st.sampled_from(["1", 1.0, None, True]))
        elif how == "bad-period":
            d["period_s"] = draw(st.sampled_from([0.0, -1.5, math.nan, math.inf, "1.5", None, True, [1.5, 1.5],
                                                  math.nextafter(design.period_min_s, 0.0),
                                                  math.nextafter(design.period_max_s, math.inf), 1e-300, 1e10]))
        elif how == "missing-field":
            field = draw(st.sampled_from(["id", "phi0", "amplitude", "period_s", "boats"]))
            if field in ("period_s", "boats"):
                del d[field]
            else:
                del boats[i][field]
        elif how == "unknown-field":
            name = draw(st.sampled_from(["amplitud", "phase", "extra"]))
            if draw(st.booleans()):
                d[name] = 1.0
            else:
                boats[i][name] = 1.0
        else:  # not-an-object
            return draw(st.sampled_from([[], "command", 1.5, None, [d]]))
        return d

    if valid is True:
        return _valid()
    if valid is False:
        return _malformed()
    return st.one_of(_valid(), _malformed())


# ---------------------------------------------------------------------- setpoints
@_reads_as_call
def setpoints(
    *,
    min_length: int = 1,
    max_length: int = 20,
    surge: bool = True,
    yaw: bool = True,
    max_speed: float = 0.3,
) -> st.SearchStrategy:
    """Sequences of :class:`~modboat_verify.model.controller.Setpoint`, one per cycle.

    Parameters
    ----------
    min_length, max_length : int
        Number of cycles.
    surge, yaw : bool
        Whether the surge (``v_d``) and yaw (``theta_des``) loops may be
        commanded; a loop may also be switched off (``None``) mid-sequence.
    max_speed : float, m/s
        ``|v_d| <= max_speed``.

    Returns
    -------
    SearchStrategy of list of Setpoint
        Holds, steps, reversals of ``v_d`` (forward to reverse flips the
        centrelines), yaw steps across the ``+-pi`` wrap and loops switched on
        and off.  Shrinks toward one cycle of ``Setpoint(0.0, 0.0)``.

    Examples
    --------
    >>> from hypothesis import given
    >>> @given(setpoints(max_length=5))
    ... def test_lengths(seq):
    ...     assert 1 <= len(seq) <= 5
    >>> test_lengths()
    """
    from ..model.controller import Setpoint

    _check_int("min_length", min_length, 1)
    _check_int("max_length", max_length, 1)
    if max_length < min_length:
        raise InvalidArgument(f"max_length={max_length!r} must be >= min_length={min_length!r}")
    if not surge and not yaw:
        raise InvalidArgument("surge=False and yaw=False leave nothing to command")
    if isinstance(max_speed, bool) or not isinstance(max_speed, (int, float)) or not (0 < max_speed < math.inf):
        raise InvalidArgument(f"max_speed={max_speed!r} must be a positive finite speed in m/s")
    finite = {"allow_nan": False, "allow_infinity": False}
    speed = st.one_of(
        st.just(0.0),
        st.sampled_from([max_speed, -max_speed, 0.5 * max_speed, -0.5 * max_speed]),
        st.floats(-max_speed, max_speed, **finite),
    )
    heading = st.one_of(
        st.just(0.0),
        st.sampled_from([math.pi, -math.pi, math.pi - 1e-9, -math.pi + 1e-9, math.pi / 2, -math.pi / 2]),
        st.floats(-math.pi, math.pi, **finite),
    )

    @st.composite
    def _sequence(draw):
        n = draw(st.integers(min_length, max_length))
        v = draw(speed) if surge else None
        th = draw(heading) if yaw else None
        out = []
        for _ in range(n):
            out.append(Setpoint(v, th))
            change = draw(st.sampled_from(["hold", "step", "reverse", "toggle"]))
            if change == "step":
                v = draw(speed) if surge else None
                th = draw(heading) if yaw else None
            elif change == "reverse" and v is not None:
                v = -v
            elif change == "toggle":
                if surge and draw(st.booleans()):
                    v = None if v is not None else draw(speed)
                elif yaw:
                    th = None if th is not None else draw(heading)
                if v is None and th is None:  # keep at least one loop on
                    th = draw(heading) if yaw else None
                    v = draw(speed) if v is None and th is None else v
        return out

    return _sequence()


# ---------------------------------------------------------------------- cycle commands
@_reads_as_call
def cycle_commands(lattice: Lattice | None = None, *, design=None) -> st.SearchStrategy:
    """Parsed, valid :class:`~modboat_verify.model.command.CycleCommand` values.

    Parameters
    ----------
    lattice : Lattice, optional
        The boats addressed; default a lattice drawn by :func:`lattices`
        (up to 6 boats).
    design : TailDesign, optional
        ``A_max`` and the admissible periods; default the paper's.

    Returns
    -------
    SearchStrategy of CycleCommand
        Every value passes ``CycleCommand.from_dict(..., design=design,
        lattice=lattice)``; safe or not is the guard's question.

    Examples
    --------
    >>> from hypothesis import given
    >>> @given(cycle_commands(Lattice.from_file("L")))
    ... def test_five_boats(c):
    ...     assert len(c.boats) == 5
    >>> test_five_boats()
    """
    if lattice is not None and not isinstance(lattice, Lattice):
        raise InvalidArgument(f"lattice={lattice!r} must be a Lattice or None")
    if design is not None and not isinstance(design, TailDesign):
        raise InvalidArgument(f"design={design!r} must be a TailDesign or None")
    d = design if design is not None else _paper()
    lats = st.just(lattice) if lattice is not None else lattices(max_boats=6, design=design)
    return lats.flatmap(
        lambda lat: commands(lat, valid=True, design=d).map(
            lambda data: CycleCommand.from_dict(data, design=d, lattice=lat)
        )
    )


@_reads_as_call
def general_commands(lattice: Lattice | None = None, *, design=None) -> st.SearchStrategy:
    """Valid :class:`~modboat_verify.model.general.GeneralCommand` values that shrink toward the paper's commands.

    Each boat's centreline is drawn from ``{0, pi}`` first and from
    ``[-pi, pi]`` otherwise, its phase from the paper's (``0`` for ``phi0 = 0``,
    ``pi`` for ``phi0 = pi``) first and from ``[-pi, pi]`` otherwise, so a
    failing example shrinks toward a restricted command where one fails too.

    Parameters
    ----------
    lattice : Lattice, optional
        The boats addressed; default a lattice drawn by :func:`lattices` (up to 6 boats).
    design : TailDesign, optional
        ``A_max`` and the admissible periods; default the paper's.

    Examples
    --------
    >>> from hypothesis import given
    >>> @given(general_commands(Lattice.from_file("L")))
    ... def test_five_boats(c):
    ...     assert len(c.boats) == 5
    >>> test_five_boats()
    """
    if lattice is not None and not isinstance(lattice, Lattice):
        raise InvalidArgument(f"lattice={lattice!r} must be a Lattice or None")
    if design is not None and not isinstance(design, TailDesign):
        raise InvalidArgument(f"design={design!r} must be a TailDesign or None")
    d = design if design is not None else _paper()

    @st.composite
    def boat(draw, bid):
        phi0 = draw(st.one_of(st.sampled_from([0.0, math.pi]), st.floats(-math.pi, math.pi)))
        paper = 0.0 if phi0 == 0.0 else math.pi
        phase = draw(st.one_of(st.just(paper), st.floats(-math.pi, math.pi)))
        amp = draw(st.floats(0.0, d.amplitude_max))
        return GeneralBoatCommand(bid, phi0, amp, phase)

    def build(lat):
        period = st.one_of(st.just(float(d.period_s)), st.floats(d.period_min_s, d.period_max_s))
        return st.tuples(period, st.tuples(*(boat(b) for b in lat.ids))).map(lambda pb: GeneralCommand(*pb))

    lats = st.just(lattice) if lattice is not None else lattices(max_boats=6, design=design)
    return lats.flatmap(build)


def register_type_strategies() -> None:
    """Register TailDesign, Lattice, CycleCommand and BoatCommand with ``st.register_type_strategy``.

    Called when this module is imported; calling it again is harmless.
    Afterwards ``st.from_type(T)`` (and ``st.builds`` of anything that takes
    one of these as an annotated argument) draws valid values.
    """
    st.register_type_strategy(TailDesign, designs())
    st.register_type_strategy(Lattice, lattices(max_boats=6))
    st.register_type_strategy(CycleCommand, cycle_commands())
    st.register_type_strategy(BoatCommand, cycle_commands().map(lambda c: c.boats[0]))
    st.register_type_strategy(GeneralCommand, general_commands())


register_type_strategies()
