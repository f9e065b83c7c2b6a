"""The proxy's input and output: boat messages, addresses, the allow list, drop counts (internal to the proxy)."""

from __future__ import annotations

import importlib
import json
import logging
import socket
import tomllib
from pathlib import Path

__all__ = ['format_boat_message', 'load_boats', 'parse_address', 'resolve_address', 'load_formatter', 'AllowList', 'DropCounts',
           'stop_messages']

log = logging.getLogger("modboat_verify.runtime.proxy")


def format_boat_message(boat: dict, *, period_s: float, cycle: int, session: str) -> bytes:
    """The default per-boat message: one UTF-8 JSON object (see the module docstring).

    Parameters
    ----------
    boat : dict
        ``{"id": int, "phi0": float (rad, 0 or pi), "amplitude": float (rad)}``; under general
        waveforms also ``"phase": float (rad)``, written after the amplitude.
    period_s : float, s
    cycle : int
        The guard's decision number.
    session : str
        Random per proxy run.

    Examples
    --------
    >>> format_boat_message({"id": 3, "phi0": 0.0, "amplitude": 1.2}, period_s=1.5, cycle=17, session="ab")
    b'{"id":3,"session":"ab","cycle":17,"period_s":1.5,"phi0":0.0,"amplitude":1.2}'
    """
    # repr of a finite float is valid JSON and round-trips exactly; the guard only releases finite values
    return (
        f'{{"id":{int(boat["id"])},"session":{json.dumps(str(session))},"cycle":{int(cycle)},'
        f'"period_s":{float(period_s)!r},"phi0":{float(boat["phi0"])!r},"amplitude":{float(boat["amplitude"])!r}'
        + (f',"phase":{float(boat["phase"])!r}}}' if "phase" in boat else "}")  # general waveforms carry a phase
    ).encode("utf-8")


def parse_address(text, *, what: str = "address") -> tuple[str, int]:
    """``"host:port"`` → ``(host, port)``; the port must be in 0..65535.

    Raises
    ------
    ValueError
        Not of that form (the message names ``what`` and the value).

    Examples
    --------
    >>> parse_address("127.0.0.1:9000")
    ('127.0.0.1', 9000)
    """
    if not isinstance(text, str) or ":" not in text:
        raise ValueError(f"{what}={text!r} must be 'host:port'")
    host, _, port = text.rpartition(":")
    host = host.strip("[]")
    try:
        p = int(port)
    except ValueError:
        raise ValueError(f"{what}={text!r}: port {port!r} is not an integer") from None
    if not host or not 0 <= p <= 65535:
        raise ValueError(f"{what}={text!r} must be 'host:port' with port in 0..65535")
    return host, p


def resolve_address(addr, *, what: str = "address"):
    """``(host, port)`` -> ``(family, sockaddr)``, resolved once (IPv4 or IPv6, the first the resolver gives).

    Raises
    ------
    ValueError
        The host does not resolve (the message names ``what``).

    Examples
    --------
    >>> resolve_address(("127.0.0.1", 9))[1]
    ('127.0.0.1', 9)
    """
    host, port = addr[0], addr[1]
    try:
        infos = socket.getaddrinfo(host, port, socket.AF_UNSPEC, socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError, OSError) as exc:
        raise ValueError(f"{what} host {host!r} cannot be resolved: {exc}") from None
    infos = [i for i in infos if i[0] in (socket.AF_INET, socket.AF_INET6)]
    if not infos:
        raise ValueError(f"{what} host {host!r} resolves to no IPv4 or IPv6 address")
    family, _, _, _, sockaddr = infos[0]
    return family, tuple(sockaddr)


def load_boats(path, lattice) -> dict[int, tuple[str, int]]:
    """Read ``BOATS.toml``: the UDP address of every boat of ``lattice``.

    Raises
    ------
    ValueError
        Unreadable file, bad TOML, a missing ``[boats]`` table, an id that is
        not an integer, a bad address, or boats missing from / unknown to the
        lattice (the message names them).

    Examples
    --------
    >>> import tempfile, os
    >>> from modboat_verify import Lattice
    >>> p = os.path.join(tempfile.mkdtemp(), "boats.toml")
    >>> _ = open(p, "w").write('[boats]\\n1 = "127.0.0.1:7001"\\n2 = "127.0.0.1:7002"\\n')
    >>> load_boats(p, Lattice.from_ascii("##"))[2]
    ('127.0.0.1', 7002)
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"boats file {str(p)!r} cannot be read: {exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"boats file {str(p)!r} is not valid TOML: {exc}") from None
    table = data.get("boats")
    extra = [k for k in data if k != "boats"]
    if extra:
        raise ValueError(f"boats file {str(p)!r}: unknown table or key {extra[0]!r}; only [boats] is allowed")
    if not isinstance(table, dict):
        raise ValueError(f"boats file {str(p)!r} needs a [boats] table of id = \"host:port\"")
    out: dict[int, tuple[str, int]] = {}
    for key, value in table.items():
        try:
            bid = int(key)
        except ValueError:
            raise ValueError(f"boats file {str(p)!r}: boat id {key!r} is not an integer") from None
        if bid in out:
            raise ValueError(f"boats file {str(p)!r}: boat id {bid} appears twice")
        out[bid] = parse_address(value, what=f"boats.{key}")
    missing = sorted(set(lattice.ids) - set(out))
    unknown = sorted(set(out) - set(lattice.ids))
    if missing:
        raise ValueError(f"boats file {str(p)!r} has no address for boats {missing}")
    if unknown:
        raise ValueError(f"boats file {str(p)!r} names boats {unknown} that are not in the configuration")
    return out


def load_formatter(spec: str):
    """``"module:function"`` → the function (a replacement for :func:`format_boat_message`).

    Raises
    ------
    ValueError
        Not of that form, or the module or function cannot be found.
    """
    if not isinstance(spec, str) or ":" not in spec:
        raise ValueError(f"formatter={spec!r} must be 'module:function'")
    mod, _, fn = spec.partition(":")
    try:
        f = getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"formatter={spec!r} cannot be loaded: {exc}") from None
    if not callable(f):
        raise ValueError(f"formatter={spec!r} is not callable")
    return f



class AllowList:
    """Senders whose datagrams are heard: ``"host"`` (any port) or ``"host:port"`` entries.

    Names are resolved once (IPv4 and IPv6; ``"::1"`` or ``"[::1]:6000"``).  ``sender in allow`` is one set lookup.

    Raises
    ------
    ValueError
        An entry that cannot be resolved or parsed, or an empty list.

    Examples
    --------
    >>> a = AllowList(["127.0.0.1:9000", "localhost"])
    >>> ("127.0.0.1", 9000) in a, ("127.0.0.1", 1) in a
    (True, True)
    >>> ("127.0.0.2", 9000) in AllowList(["127.0.0.1:9000"])
    False
    """

    def __init__(self, entries):
        if isinstance(entries, str):
            entries = [entries]
        self.hosts: set[str] = set()
        self.pairs: set[tuple[str, int]] = set()
        for e in entries:
            if not isinstance(e, str) or not e:
                raise ValueError(f"allow entry {e!r} must be 'host' or 'host:port'")
            # "host", "host:port", "[v6]:port", or a bare IPv6 address (more than one colon, no brackets)
            with_port = e.startswith("[") or e.count(":") == 1
            host, port = (parse_address(e, what="allow entry") if with_port else (e, None))
            try:
                ips = {info[4][0] for info in socket.getaddrinfo(host, None, socket.AF_UNSPEC)
                       if info[0] in (socket.AF_INET, socket.AF_INET6)}
            except socket.gaierror as exc:
                raise ValueError(f"allow host {host!r} cannot be resolved: {exc}") from None
            if port is None:
                self.hosts |= ips
            else:
                self.pairs |= {(ip, port) for ip in ips}
        if not self.hosts and not self.pairs:
            raise ValueError("the sender allowlist is empty: nothing would be heard")

    def __contains__(self, sender) -> bool:
        return sender[0] in self.hosts or (sender[0], sender[1]) in self.pairs

    def __repr__(self) -> str:
        items = sorted(self.hosts) + [f"{h}:{p}" for h, p in sorted(self.pairs)]
        return f"AllowList({items!r})"


class DropCounts:
    """Datagrams that were not decided, counted by reason, with the first example of each (for one record)."""

    def __init__(self):
        self.counts: dict[str, int] = {}
        self.examples: dict[str, dict] = {}
        self.total: dict[str, int] = {}

    def add(self, reason: str, sender=None, data: bytes | None = None, detail: str | None = None) -> None:
        n = self.counts.get(reason)
        if n is None:
            self.counts[reason] = 1
            ex = {}
            if sender is not None:
                ex["sender"] = f"{sender[0]}:{sender[1]}"
            if data is not None:
                ex["bytes"] = len(data)
                ex["head"] = bytes(data[:64]).decode("utf-8", errors="replace")
            if detail:
                ex["detail"] = str(detail)[:200]
            self.examples[reason] = ex
        else:
            self.counts[reason] = n + 1
        self.total[reason] = self.total.get(reason, 0) + 1

    def __bool__(self) -> bool:
        return bool(self.counts)

    def take(self) -> tuple[dict, dict]:
        """The counts and examples since the last take, and reset them."""
        c, e = self.counts, self.examples
        self.counts, self.examples = {}, {}
        return c, e


def stop_messages(boats, phi0: dict, *, period_s: float, cycle: int, session: str, formatter=None) -> list:
    """``(address, bytes)`` of the plain stop for every boat: amplitude 0 on ``phi0[id]`` (default 0).

    Used when no guard is there to check a stop (start-up, a failure of the
    guard itself): the stop moves each boat only to its centreline.
    """
    fmt = formatter or format_boat_message
    out = []
    for bid, addr in boats.items():
        msg = fmt({"id": bid, "phi0": float(phi0.get(bid, 0.0)), "amplitude": 0.0}, period_s=period_s, cycle=cycle,
                  session=session)
        out.append((addr, msg))
    return out
