"""Signals that arrive while ``guard serve`` starts (internal): installed before anything slow is imported.

:func:`install` is called by the command line before it builds its parser
(which imports the numerical modules, about a second) when the command is
``guard serve``; a SIGINT or SIGTERM until the proxy's own handlers take over
is remembered in :data:`PENDING`, and the proxy, once its guard is ready,
sends the stop plan proven from the logged state and exits.
"""

from __future__ import annotations

import signal

__all__ = ["PENDING", "install", "restore"]

#: names of the signals received during start-up, in order
PENDING: list[str] = []
_OLD: dict = {}


def _remember(signum, frame) -> None:
    PENDING.append(signal.Signals(signum).name)


def install() -> None:
    """Remember SIGINT and SIGTERM from now on (idempotent)."""
    if not _OLD:
        for sig in (signal.SIGINT, signal.SIGTERM):
            _OLD[sig] = signal.signal(sig, _remember)


def restore() -> None:
    """Put the previous handlers back."""
    while _OLD:
        sig, h = _OLD.popitem()
        signal.signal(sig, h)
