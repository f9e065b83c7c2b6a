"""``modboat-verify guard serve`` (the UDP proxy) and ``modboat-verify audit FILE`` (a log's summary)."""

from __future__ import annotations

import json
import logging
import socket
import sys
import time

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
    s.add_argument("--proofs", action="store_true",
                   help="log each released command's leaf evidence, for audit --check (milliseconds per decision)")
    s.add_argument("--no-fsync", action="store_true",
                   help="do not fsync each audit record (survives a killed process, not a power cut)")
    s.add_argument("--mode", choices=("reject", "repair"), default="reject")
    s.add_argument("--transition", choices=("synchronized", "equal-speed", "independent", "phase-locked"), default=None,
                   help="motor model of the cycle-boundary jump (default: the design's [motors] model, "
                        "independent where it declares none)")
    add_margin_mm(s, what="required clearance")
    s.add_argument("--observe", action="store_true",
                   help="REPORT ONLY: decide and log, but forward the controller's commands unchanged")
    s.add_argument("--watchdog-periods", type=float, default=3.0, metavar="K",
                   help="safe stop after K periods without a valid command (default 3)")
    s.add_argument("--allow", nargs="+", default=["127.0.0.1"], metavar="HOST[:PORT]",
                   help="senders that are heard: a host (any port) or host:port (default 127.0.0.1)")
    s.add_argument("--freshness-ms", type=float, default=None, metavar="MS",
                   help="never decide a command that waited longer than this, ms (default: a tenth of the period)")
    s.add_argument("--reply", action="store_true",
                   help="send the controller one datagram per decision: cycle, verdict, reasons (and its seq)")
    s.add_argument("--max-bytes", type=int, default=None, metavar="N", help="drop larger datagrams")
    s.add_argument("--formatter", metavar="MODULE:FUNCTION", help="per-boat message formatter")
    s.add_argument("--resume-from-log", action="store_true",
                   help="start from the last command released in --audit-log instead of from rest; the first "
                        "command is checked from every combination of the last two released states")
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
    a.add_argument("--check", action="store_true",
                   help="re-verify every released command offline with the independent proof checker (the log "
                        "must come from a guard with proofs on, e.g. guard serve --proofs); exit 1 if one fails")
    a.add_argument("--json", action="store_true", help="print JSON (SI units in the key names)")
    a.set_defaults(func=run_audit)


def _last_released(path, lattice):
    """The last command released in an audit log for this lattice (None: none)."""
    got = _last_two_released(path, lattice)
    return got[-1] if got else None


def _last_two_released(path, lattice) -> list:
    """The last two commands released in an audit log for this lattice, oldest first (fewer if there are not)."""
    from ..runtime.audit import read_audit

    last: list = []
    for r in read_audit(path).records:
        if r.get("type") == "open" and r.get("ids") != list(lattice.ids):
            last = []
        if r.get("type") == "decision":
            rel = r.get("released")
            rel = r.get("output") if rel == "output" else rel
            if isinstance(rel, dict):
                last = (last + [rel])[-2:]
    return last


class _StopBeforeReady(Exception):
    pass


def run_serve(args) -> int:
    import secrets
    import signal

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
        stop_messages,
    )

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s: %(message)s",
                        stream=sys.stderr)
    design = TailDesign.from_toml(args.design) if args.design else TailDesign.modboat()
    lattice = Lattice.from_file(args.config, design=design)
    boats = load_boats(args.boats, lattice)
    listen = parse_address(args.listen, what="--listen")
    formatter = load_formatter(args.formatter) if args.formatter else format_boat_message
    if args.freshness_ms is not None and not (args.freshness_ms > 0 and args.freshness_ms < float("inf")):
        raise ValueError(f"--freshness-ms={args.freshness_ms!r} must be a positive number of ms")
    session = secrets.token_hex(4)
    history: list = []
    if args.resume_from_log:
        if not args.audit_log:
            raise ValueError("--resume-from-log needs --audit-log")
        history = _last_two_released(args.audit_log, lattice)
    initial = history[-1] if history else None
    phi0 = {b["id"]: b["phi0"] for b in initial["boats"]} if initial else {}
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def plain_stop(why: str) -> None:
        # Before the guard is ready nothing can be checked: amplitude 0 on the last known centrelines.
        for addr, msg in stop_messages(boats, phi0, period_s=design.period_s, cycle=0, session=session,
                                       formatter=formatter):
            try:
                out.sendto(msg, addr)
            except OSError as exc:
                print(f"stop to {addr[0]}:{addr[1]} failed: {exc}", file=sys.stderr, flush=True)
        print(f"{why}: plain stop sent to {len(boats)} boats", file=sys.stderr, flush=True)

    def early(signum, frame):
        if not args.observe:
            plain_stop(f"signal {signal.Signals(signum).name} during start-up")
        raise _StopBeforeReady(signal.Signals(signum).name)

    old = {sig: signal.signal(sig, early) for sig in (signal.SIGINT, signal.SIGTERM)}
    log = None
    try:
        if not args.observe:
            plain_stop("start-up, before the guard is ready")  # a restarted proxy does not know the boats' state
        log = AuditLog(args.audit_log, fsync=not args.no_fsync) if args.audit_log else None
        if log is not None and not args.observe:
            log.write_or_defer({"type": "event", "time_unix_s": time.time(), "event": "start-up stop",
                                "detail": "plain stop (amplitude 0 on the last known centrelines) sent as cycle 0 "
                                          "before the guard was ready", "session": session})
        if args.observe:
            banner = "OBSERVE MODE: REPORT ONLY. Commands are checked and logged but forwarded UNCHANGED; " \
                     "the guard will NOT stop unsafe commands."
            print("!" * len(banner), banner, "!" * len(banner), sep="\n", file=sys.stderr, flush=True)
        print("building the checker's fields (cached on disk after the first run) ...", file=sys.stderr, flush=True)
        guard = Guard(lattice, design, margin=args.margin_mm * 1e-3, transition=args.transition, mode=args.mode,
                      audit_log=log, observe=args.observe, initial=initial, uncertain=history[:-1],
                      proofs=args.proofs)
        proxy = GuardProxy(guard, boats, listen=listen, allow=args.allow, watchdog_periods=args.watchdog_periods,
                           max_bytes=args.max_bytes if args.max_bytes is not None else DEFAULT_MAX_BYTES,
                           formatter=formatter, session=session, reply=args.reply,
                           freshness_s=None if args.freshness_ms is None else args.freshness_ms * 1e-3)
    except _StopBeforeReady as exc:
        if log is not None:
            log.close({"decisions": 0, "reason": f"signal {exc} during start-up"})
        return 0
    try:
        host, port = proxy.address
        # From here the proxy's own handlers take over (installed by serve): the guard's stop, then serve.
        proxy.serve(install_signals=True, start_stop=not args.observe, ready=lambda: print(
            f"guard proxy listening on {host}:{port} ({lattice.n} boats, {len(guard.pairs)} pairs, mode {args.mode}, "
            f"{guard.transition} motors, margin {args.margin_mm:g} mm, watchdog {args.watchdog_periods:g} periods, "
            f"audit log {args.audit_log or 'none'}{', OBSERVE ONLY' if args.observe else ''}, from "
            f"{'the logged state' if initial else 'rest'}; session {proxy.session})",
            file=sys.stderr, flush=True))
    except _StopBeforeReady:
        pass  # a signal between the guard's construction and serve's handlers: serve's finally sent the stop
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
        if log is not None:
            try:
                log.close({"decisions": guard.cycle})
            except Exception as exc:  # noqa: BLE001
                print(f"closing the audit log failed: {exc}", file=sys.stderr, flush=True)
        out.close()
    print(f"guard proxy stopped: {proxy.stats}; not decided: {proxy.drop_totals}", file=sys.stderr, flush=True)
    return 0


#: Record types a guard writes (see modboat_verify.runtime.audit).
_AUDIT_TYPES = ("open", "decision", "event", "close")


def run_audit(args) -> int:
    from ..runtime.audit import AuditError, format_summary, read_audit, summarize

    if args.check:
        from ..independent.check_audit import check_audit

        res = check_audit(args.file)
        if args.json:
            print(json.dumps({"verified": res.verified, "problems": res.problems, "decisions": res.decisions,
                              "proven": res.proven, "unproven_stops": res.unproven_stops, "leaves": res.leaves,
                              "seconds": round(res.seconds, 3)}, indent=2, allow_nan=False))
        else:
            print(res.summary())
        return 0 if res.verified else 1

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
