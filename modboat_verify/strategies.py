"""Public Hypothesis strategies for modboat-verify's values, for the suite's and users' tests.

>>> from hypothesis import given
>>> from modboat_verify.strategies import lattices, wrenches
>>> @given(lattices(min_columns=2).flatmap(lambda lat: wrenches(lat).map(lambda w: (lat, w))))
... def test_something(lat_and_wrench): ...

Strategies are plural nouns with keyword arguments; every one shrinks toward
small, simple values (few boats, a straight row, zero-ish wrenches).
Importing this module needs ``hypothesis`` (a test dependency).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from .lattice import Lattice

__all__ = ["lattices", "wrenches"]


def _check_int(name: str, v, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise InvalidArgument(f"{name}={v!r} must be an integer >= {lo}")
    return v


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
        from .design import TailDesign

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
            from .allocation import allocate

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
