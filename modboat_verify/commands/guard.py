"""``modboat-verify guard serve`` (the UDP proxy) and ``modboat-verify audit FILE`` (a log's summary)."""

from __future__ import annotations

import json
import logging
import sys

from ._options import add_margin_mm

__all__ = ["register", "run_serve", "run_audit"]


def register(subparsers) -> None:
    g = subparsers.add_parser(
        "guard",
        help="run the runtime guard as a UDP proxy between a controller and the boats",
        description="The runtime guard (docs/conventions.md §6): every cycle command is checked before any boat receives it.",
    )
    gs = g.add_subparsers(dest="guard_command", metavar="SUBCOMMAND")
    s = gs.add_parser(
        "serve",
        help="receive JSON commands over UDP, check them, send each boat its own message",
        description=(
            "Receive one JSON cycle command per UDP datagram, decide it with the guard (pass, repair, reject), "
            "write the audit record, then send each boat its parameters at the address BOATS.toml gives. "
            "A watchdog sends the safe stop after K periods without a valid command; SIGINT/SIGTERM send the "
            "safe stop and close the log."
        ),
    )
    s.add_argument("--config", required=True, metavar="LATTICE", help="configuration file or embedded name")
    s.add_argument("--boats", required=True, metavar="BOATS.toml", help="[boats] id = \"host:port\" table")
    s.add_argument("--listen", required=True, metavar="HOST:PORT", help="where commands arrive (port 0: any)")
    s.add_argument("--design", metavar="D", help="design file (TOML); default the paper's Modboat")
    s.add_argument("--audit-log", metavar="FILE", help="append-only JSON-lines audit log")
    s.add_argument("--no-fsync", action="store_true",
                   help="do not fsync each audit record (survives a killed process, not a power cut)")
    s.add_argument("--mode", choices=("reject", "repair"), default="reject")
    s.add_argument("--transition", choices=("synchronized", "independent"), default="synchronized",
                   help="motor model of the cycle-boundary jump (docs/conventions.md §5 X)")
    add_margin_mm(s, what="required clearance")
    s.add_argument("--observe", action="store_true",
                   help="REPORT ONLY: decide and log, but forward the controller's commands unchanged")
    s.add_argument("--watchdog-periods", type=float, default=3.0, metavar="K",
                   help="safe stop after K periods without a valid command (default 3)")
    s.add_argument("--allow", nargs="+", default=["127.0.0.1"], metavar="HOST",
                   help="sender hosts that are heard (default 127.0.0.1)")
    s.add_argument("--max-bytes", type=int, default=None, metavar="N", help="drop larger datagrams")
    s.add_argument("--formatter", metavar="MODULE:FUNCTION", help="per-boat message formatter")
    s.add_argument("--resume-from-log", action="store_true",
                   help="start from the last command released in --audit-log instead of from rest")
    s.set_defaults(func=run_serve)
    g.set_defaults(func=lambda args: (g.print_help(), 2)[1])

    a = subparsers.add_parser(
        "audit",
        help="summarise a guard audit log",
        description="Decisions by verdict, interventions, least clearance seen, latency percentiles; "
        "a torn last line (writer killed mid-record) is reported and ignored. Exit 0 with a summary, 2 when "
        "FILE cannot be read or holds no audit record (not a guard's log).",
    )
    a.add_argument("file", metavar="FILE")
    a.add_argument("--json", action="store_true", help="print JSON (SI units in the key names)")
    a.set_defaults(func=run_audit)


def _last_released(path, lattice):
    from ..runtime.audit import read_audit

    last = None
    for r in read_audit(path).records:
        if r.get("type") == "open":
            last = None if r.get("ids") != list(lattice.ids) else last
        if r.get("type") == "decision":
            rel = r.get("released")
            rel = r.get("output") if rel == "output" else rel
            if rel is not None:
                last = rel
    return last


def run_serve(args) -> int:
    from ..model.design import TailDesign
    from ..model.lattice import Lattice
    from ..runtime.audit import AuditLog
    from ..runtime.guard import Guard
    from ..runtime.proxy import (
        DEFAULT_MAX_BYTES,
        GuardProxy,
        format_boat_message,
        load_boats,
        load_formatter,
        parse_address,
    )

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s: %(message)s",
                        stream=sys.stderr)
    design = TailDesign.from_toml(args.design) if args.design else TailDesign.modboat()
    lattice = Lattice.from_file(args.config, design=design)
    boats = load_boats(args.boats, lattice)
    listen = parse_address(args.listen, what="--listen")
    formatter = load_formatter(args.formatter) if args.formatter else format_boat_message
    initial = None
    if args.resume_from_log:
        if not args.audit_log:
            raise ValueError("--resume-from-log needs --audit-log")
        initial = _last_released(args.audit_log, lattice)
    log = AuditLog(args.audit_log, fsync=not args.no_fsync) if args.audit_log else None
    if args.observe:
        banner = "OBSERVE MODE: REPORT ONLY. Commands are checked and logged but forwarded UNCHANGED; " \
                 "the guard will NOT stop unsafe commands."
        print("!" * len(banner), banner, "!" * len(banner), sep="\n", file=sys.stderr, flush=True)
    print("building the checker's fields (cached on disk after the first run) ...", file=sys.stderr, flush=True)
    guard = Guard(lattice, design, margin=args.margin_mm * 1e-3, transition=args.transition, mode=args.mode,
                  audit_log=log, observe=args.observe, initial=initial)
    proxy = GuardProxy(guard, boats, listen=listen, allow=args.allow, watchdog_periods=args.watchdog_periods,
                       max_bytes=args.max_bytes if args.max_bytes is not None else DEFAULT_MAX_BYTES,
                       formatter=formatter)
    host, port = proxy.address
    print(
        f"guard proxy listening on {host}:{port} ({lattice.n} boats, {len(guard.pairs)} pairs, mode {args.mode}, "
        f"{args.transition} motors, margin {args.margin_mm:g} mm, watchdog {args.watchdog_periods:g} periods, "
        f"audit log {args.audit_log or 'none'}{', OBSERVE ONLY' if args.observe else ''}, from "
        f"{'the logged state' if initial else 'rest'}; session {proxy.session})",
        file=sys.stderr,
        flush=True,
    )
    try:
        proxy.serve(install_signals=True)
    finally:
        if log is not None:
            log.close({"decisions": guard.cycle})
    print(f"guard proxy stopped: {proxy.stats}", file=sys.stderr, flush=True)
    return 0


#: Record types a guard writes (see modboat_verify.runtime.audit).
_AUDIT_TYPES = ("open", "decision", "event", "close")


def run_audit(args) -> int:
    from ..runtime.audit import AuditError, format_summary, read_audit, summarize

    contents = read_audit(args.file)
    ours = sum(1 for r in contents.records if r.get("type") in _AUDIT_TYPES)
    if ours == 0:
        n = len(contents.records) + len(contents.corrupt) + (contents.torn is not None)
        raise AuditError(
            f"{args.file!r} is not a guard audit log: none of its {n} line(s) is a record of type "
            f"{'/'.join(_AUDIT_TYPES)}"
        )
    s = summarize(contents)
    if args.json:
        print(json.dumps(s, indent=2, allow_nan=False))
    else:
        print(format_summary(s))
    return 0
