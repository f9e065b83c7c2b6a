"""``modboat-verify guard serve`` (the UDP proxy) and ``modboat-verify audit FILE`` (a log's summary)."""

from __future__ import annotations

import json
import logging
import os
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
            "Every stop (watchdog after K periods without a valid command, a rejected command, SIGINT/SIGTERM) "
            "sends the proven stop plan stored with the state, one command per cycle."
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
                   help="start from the last command released in --audit-log instead of from rest and send the "
                        "stop plan proven from every combination of the last two released states first (a "
                        "missing log: a fresh install, at rest); without it nothing is sent at start-up")
    s.add_argument("--waveform", choices=("paper", "general"), default="paper",
                   help="paper: phi0 in {0, pi}, no phase (default); general: any phi0 in [-pi, pi], amplitude "
                        "and phase per boat (docs/general.md; no --resume-from-log)")
    s.add_argument("--stop-steps", type=int, default=4, metavar="K",
                   help="most commands in a stop plan: a command passes only if a proven plan of at most K "
                        "commands takes every boat to amplitude 0 from the state it leads to (default 4)")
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
    from ..runtime.audit import last_released

    return last_released(path, lattice.ids, 2) or []


def run_serve(args) -> int:
    from . import _early

    # Signals first, before anything slow (imports, the log, the checker's fields; the command line installs
    # them before it imports anything numerical): one that arrives during start-up is remembered, and the stop
    # plan proven from the logged state is sent once the guard is ready.
    _early.install()
    try:
        return _serve(args, _early.PENDING)
    finally:
        _early.restore()


def _serve(args, pending) -> int:
    import secrets

    from ..model.design import TailDesign
    from ..model.lattice import Lattice
    from ..runtime.audit import AuditLog, last_released
    from ..runtime.guard import Guard
    from ..runtime.proxy import (
        DEFAULT_MAX_BYTES,
        GuardProxy,
        format_boat_message,
        load_boats,
        load_formatter,
        parse_address,
        resolve_address,
    )

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s: %(message)s",
                        stream=sys.stderr)
    design = TailDesign.from_toml(args.design) if args.design else TailDesign.modboat()
    lattice = Lattice.from_file(args.config, design=design)
    boats = load_boats(args.boats, lattice)
    listen = parse_address(args.listen, what="--listen")
    # Addresses resolved once, before anything is locked, built or sent: an unresolvable boat is exit 2.
    _, listen_addr = resolve_address(listen, what="--listen")
    for k, a in boats.items():
        _, ba = resolve_address(a, what=f"boat {k}")
        if listen_addr[1] != 0 and ba[:2] == listen_addr[:2]:
            raise ValueError(f"boat {k}'s address {a[0]}:{a[1]} is the proxy's own --listen address")
    formatter = load_formatter(args.formatter) if args.formatter else format_boat_message
    if args.freshness_ms is not None and not (args.freshness_ms > 0 and args.freshness_ms < float("inf")):
        raise ValueError(f"--freshness-ms={args.freshness_ms!r} must be a positive number of ms")
    session = secrets.token_hex(4)
    if args.resume_from_log and not args.audit_log:
        raise ValueError("--resume-from-log needs --audit-log")
    if args.waveform == "general" and args.resume_from_log:
        raise ValueError("--waveform general takes no --resume-from-log (docs/general.md)")
    # One writer: the log is locked before anything is read from it, written or sent (exit 2 otherwise).
    existed = bool(args.audit_log) and os.path.exists(args.audit_log)
    log = AuditLog(args.audit_log, fsync=not args.no_fsync) if args.audit_log else None
    try:
        history: list = []
        if args.resume_from_log:
            got = last_released(args.audit_log, lattice.ids, 2)
            history = got or []
            state = ("a fresh install (no log yet): no boat has been commanded by this proxy; the boats are at rest"
                     if not existed else
                     "no command released for this configuration in the log; the boats are at rest"
                     if not history else
                     f"resumed from the log: the last {len(history)} released command(s); the first stop is "
                     "proven from every combination of them")
        else:
            state = ("not resumed (no --resume-from-log): the boats are taken to be at rest, nothing is known "
                     "of them, and nothing is sent before the controller's first command")
            if args.audit_log:
                prev = last_released(args.audit_log, lattice.ids, 1)
                if prev and any(b.get("amplitude") for b in prev[0].get("boats", []) if isinstance(b, dict)):
                    print("WARNING: the log's last released command still moves boats; without "
                          "--resume-from-log the guard does not know it. Use --resume-from-log.",
                          file=sys.stderr, flush=True)
        print(f"start-up: {state}", file=sys.stderr, flush=True)
        initial = history[-1] if history else None
        if log is not None:
            log.write_or_defer({"type": "event", "time_unix_s": time.time(), "event": "start-up",
                                "detail": state, "session": session, "resumed": bool(args.resume_from_log),
                                "signals_during_start_up": list(pending)})
        if args.observe:
            banner = "OBSERVE MODE: REPORT ONLY. Commands are checked and logged but forwarded UNCHANGED; " \
                     "the guard will NOT stop unsafe commands."
            print("!" * len(banner), banner, "!" * len(banner), sep="\n", file=sys.stderr, flush=True)
        print("building the checker's fields (cached on disk after the first run) ...", file=sys.stderr, flush=True)
        guard = Guard(lattice, design, margin=args.margin_mm * 1e-3, transition=args.transition, mode=args.mode,
                      audit_log=log, observe=args.observe, initial=initial, uncertain=history[:-1],
                      proofs=args.proofs, stop_steps=args.stop_steps, waveform=args.waveform)
        proxy = GuardProxy(guard, boats, listen=listen, allow=args.allow, watchdog_periods=args.watchdog_periods,
                           max_bytes=args.max_bytes if args.max_bytes is not None else DEFAULT_MAX_BYTES,
                           formatter=formatter, session=session, reply=args.reply,
                           freshness_s=None if args.freshness_ms is None else args.freshness_ms * 1e-3)
    except BaseException:
        if log is not None:
            log.close({"decisions": 0, "reason": "start-up failed"})
        raise
    if pending:
        proxy.shutdown(f"signal {pending[0]} during start-up")
    host, port = proxy.address
    # The proxy's own handlers take over (installed by serve); with a known state the first thing sent is the
    # stop plan proven from every state the log allows; a signal already received ends serve at once after it.
    try:
        proxy.serve(install_signals=True, start_stop=bool(args.resume_from_log) and not args.observe,
                    ready=lambda: print(
            f"guard proxy listening on {host}:{port} ({lattice.n} boats, {len(guard.pairs)} pairs, mode {args.mode}, "
            f"{guard.transition} motors, margin {args.margin_mm:g} mm, watchdog {args.watchdog_periods:g} periods, "
            f"stop plans of at most {guard.stop_steps} commands, audit log {args.audit_log or 'none'}"
            f"{', OBSERVE ONLY' if args.observe else ''}, from {'the logged state' if initial else 'rest'}; "
            f"session {proxy.session})", file=sys.stderr, flush=True))
    finally:
        if log is not None:
            try:
                log.close({"decisions": guard.cycle})
            except Exception as exc:  # noqa: BLE001
                print(f"closing the audit log failed: {exc}", file=sys.stderr, flush=True)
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
