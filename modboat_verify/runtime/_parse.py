"""Command input for the guard: the fast path for plainly valid commands, the validators for the rest."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..errors import CommandError
from ..model.command import CycleCommand, check_command, screen_input

__all__ = ['CommandParser', 'OutsideDomain', 'boundary_combinations']


class OutsideDomain(CommandError):
    """Input outside the domain of commands (too deep, too big, huge integers): rejected and not recorded."""


class CommandParser:
    """Validated ``(period_s, phi0, amplitude)`` arrays in lattice order for one design and lattice.

    Parameters
    ----------
    design : TailDesign
    lattice : Lattice
    """

    def __init__(self, design, lattice):
        self.design = design
        self.lattice = lattice
        self._ids = lattice.ids
        self._index = {b: i for i, b in enumerate(self._ids)}
        self._n = len(self._ids)
        self._a_max = float(design.amplitude_max)
        self._pmin = float(design.period_min_s)
        self._pmax = float(design.period_max_s)

    def parse(self, command):
        """Validated ``(period_s, phi0, amplitude)`` arrays in lattice order; CommandError otherwise.

        A fast path accepts only what is plainly valid (exact types, ``phi0``
        exactly 0.0 or pi, amplitude in range, every boat once, no other
        fields); anything else goes to :meth:`CycleCommand.from_dict` /
        :func:`check_command`, which accept the same commands (snapping
        ``phi0`` within its tolerance) and word the reason for the rest.
        """
        fast = self.parse_fast(command)
        if fast is not None:
            return fast
        if not isinstance(command, CycleCommand):
            problem = screen_input(command)
            if problem is not None:
                raise OutsideDomain(problem)
        if isinstance(command, CycleCommand):
            cmd = check_command(command, design=self.design, lattice=self.lattice)
        elif isinstance(command, Mapping):
            cmd = CycleCommand.from_dict(command, design=self.design, lattice=self.lattice)
        else:
            raise CommandError(
                f"command of type {type(command).__name__} must be a CycleCommand or a dict "
                '{"period_s": ..., "boats": [...]}'
            )
        phi0 = np.empty(self._n)
        amp = np.empty(self._n)
        index = self._index
        for b in cmd.boats:
            k = index[b.id]
            phi0[k] = b.phi0
            amp[k] = b.amplitude
        return (cmd.period_s, phi0, amp)

    def parse_fast(self, command):
        n = self._n
        index = self._index
        a_max = self._a_max
        pi = math.pi
        phi0 = np.empty(n)
        amp = np.empty(n)
        seen = bytearray(n)
        if type(command) is dict:
            if len(command) != 2:
                return None
            period = command.get("period_s")
            boats = command.get("boats")
            if type(period) is not float or not self._pmin <= period <= self._pmax or type(boats) is not list \
                    or len(boats) != n:
                return None
            for item in boats:
                if type(item) is not dict or len(item) != 3:
                    return None
                bid = item.get("id")
                p = item.get("phi0")
                a = item.get("amplitude")
                if type(bid) is not int or type(p) is not float or type(a) is not float:
                    return None
                k = index.get(bid)
                if k is None or seen[k] or not (p == 0.0 or p == pi) or not 0.0 <= a <= a_max:
                    return None
                seen[k] = 1
                phi0[k] = 0.0 if p == 0.0 else pi  # -0.0 becomes 0.0, as check_phi0 does
                amp[k] = a + 0.0
            return (period, phi0, amp)
        if type(command) is CycleCommand:
            # A CycleCommand is validated on construction; what is left is the lattice and the cap.
            boats = command.boats
            if len(boats) != n or not self._pmin <= command.period_s <= self._pmax:
                return None
            for b in boats:
                k = index.get(b.id)
                if k is None or seen[k] or not b.amplitude <= a_max:
                    return None
                seen[k] = 1
                phi0[k] = b.phi0
                amp[k] = b.amplitude
            return (command.period_s, phi0, amp)
        return None


def boundary_combinations(cells, current, states) -> list:
    """Boundary-angle vectors covering, for every neighbour pair, each boat in any of ``states``.

    Parameters
    ----------
    cells : ndarray (n, 2) of int
        The lattice's cells, ``(column, row)``.
    current : ndarray (n,), rad
        The state the guard checks from anyway (left out of the result).
    states : list of ndarray (n,), rad
        The possible states (``current`` among them).

    Returns
    -------
    list of ndarray (n,)
        A pair's two boats differ in row parity (vertical and diagonal pairs)
        or in column parity (horizontal and diagonal pairs); giving one parity
        class state X and the other state Y, for every ordered (X, Y) and both
        parities, covers every combination of every pair.
    """
    if len(states) <= 1:
        return []
    cells = np.asarray(cells)
    classes = [(cells[:, 1] % 2 == 0), (cells[:, 0] % 2 == 0)]
    out: list = []
    for x in states:
        for y in states:
            for cls in classes:
                v = np.where(cls, x, y)
                if not any(np.array_equal(v, w) for w in out) and not np.array_equal(v, current):
                    out.append(v)
    return out
