"""Link sub-commands: `harness ground` (the ground control process) and `harness bench`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from harness.commands import MAX_REPEAT, count_up_to
from harness.core.errors import HarnessError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Register `ground` and `bench`."""
    p = subparsers.add_parser(
        "ground", help="run the ground control process hosting a control law",
        description="Host a control law behind the MAVLink lockstep link until the aircraft "
        "closes the link, SIGINT/SIGTERM arrives or the parent process dies.",
    )
    p.add_argument("--law", default=None,
                   help="control law: an entry point of airstar_harness.laws (e.g. dfmrac_alr) "
                   "or module:factory (required unless --runs-from-stdin)")
    p.add_argument("--params", default=None, metavar="JSON",
                   help='the law\'s parameters as a JSON object, e.g. \'{"gamma": 5}\'')
    p.add_argument("--design", default=None,
                   help="design JSON (from `harness design`; required unless --runs-from-stdin)")
    p.add_argument("--listen", default="udp:127.0.0.1:14560",
                   help="UDP endpoint to listen on (port 0 picks a free one)")
    p.add_argument("--key", default=None, help="MAVLink 2 signing key file (64 hex digits "
                   "or a passphrase); unsigned and wrongly signed packets are dropped")
    p.add_argument("--idle-timeout", type=float, default=None, metavar="S",
                   help="exit when the aircraft has been silent for S seconds of wall clock "
                   "(counted from the start)")
    p.add_argument("--keep-serving", action="store_true",
                   help="after the aircraft closes the link, wait for the next run "
                   "(for runners that attach to this process)")
    p.add_argument("--runs-from-stdin", action="store_true",
                   help="a kept ground: serve run after run, each on the law, design, "
                   "parameters and key named by one JSON line on stdin ({\"law\": NAME, "
                   "\"design\": FILE, \"params\": {...}, \"key\": FILE or null}), answered "
                   "on stdout with 'ground: law NAME ready' or 'ground: cannot load: ...', "
                   "each in a session of its own; exits when stdin closes (how `harness run` "
                   "keeps one ground per job slot)")
    p.add_argument("--profile", default=None, metavar="FILE",
                   help="write a cProfile of the serving loop to FILE at exit")
    p.set_defaults(func=run_ground)

    b = subparsers.add_parser(
        "bench", help="benchmark legs against their baselines measured in the same process "
        "(NAME: jsbsim, law, link, card, suite, campaign, realtime, all); without NAME, "
        "frames/s of raw JSBSim, law in-process and law over UDP lockstep",
        description="harness bench NAME: N samples of the leg NAME, each printed as median "
        "[min, max] beside its baseline measured in the same process (raw JSBSim for the "
        "frame legs jsbsim, law, link, card) and their ratio; docs/results/benchmarks.md. "
        "Without NAME: the best of --repeat runs of raw JSBSim, the law in-process and over "
        "UDP lockstep (strict and pipelined), and the frame's budget.",
    )
    b.add_argument("name", nargs="?", default=None,
                   choices=("jsbsim", "law", "link", "card", "suite", "campaign", "realtime",
                            "all"),
                   help="the leg (all: every leg)")
    b.add_argument("-n", type=int, default=5, metavar="N",
                   help="samples of a NAMEd leg (5)")
    b.add_argument("--runs", type=int, default=200, metavar="R",
                   help="runs of the campaign leg's campaign (200: short_doublet.yaml, "
                   "--monte-carlo 100, two controllers, 1 worker)")
    b.add_argument("--cards", type=Path, action="append", default=[], metavar="PATH",
                   help="cards of the suite leg (default test_cards/airstar); repeatable")
    b.add_argument("--seconds", type=float, default=None,
                   help="sim seconds per leg (without NAME 60; a NAMEd frame leg's sample "
                   "and the realtime card 10)")
    b.add_argument("--law", default="dfmrac_alr", help="control law (dfmrac_alr)")
    b.add_argument("--no-pipeline", dest="pipeline", action="store_false",
                   help="skip the UDP leg with the deterministic one-frame transport delay "
                   "(a card's link.pipeline)")
    b.add_argument("--repeat", type=count_up_to(MAX_REPEAT), default=1, metavar="N",
                   help=f"fly the legs N times (at most {MAX_REPEAT}), interleaved, and keep "
                   "each leg's best (a busy machine slows some runs); with N > 1 also the "
                   "median, min and max of the ratios to the raw leg of the same repeat")
    b.add_argument("--profile", default=None, metavar="FILE",
                   help="write a cProfile of the in-process leg to FILE")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.set_defaults(func=run_bench)


def run_ground(args: argparse.Namespace) -> int:
    from harness.core.heap import freeze_loaded
    from harness.core.interrupt import StopOnSignals
    from harness.core.signing_key import load_signing_key
    from harness.ground.process import host_law, parse_params, serve
    from harness.link.lockstep import GroundProtocol
    from harness.link.transport import LOOPBACK, UdpTransport, parse_udp_endpoint

    host, port = parse_udp_endpoint(args.listen)
    if host not in (LOOPBACK, "localhost"):
        raise HarnessError(f"the ground process listens on loopback only, not {host}")
    if args.runs_from_stdin:
        return run_kept_ground(port)
    if args.law is None or args.design is None:
        raise HarnessError("harness ground needs --law and --design (or --runs-from-stdin)")
    try:
        key = load_signing_key(args.key) if args.key else None
    except ValueError as exc:
        raise HarnessError(str(exc)) from None
    law = host_law(args.law, args.design, parse_params(args.params))
    freeze_loaded()  # what the ground loaded, out of its collections (harness.core.heap)
    with StopOnSignals() as stop:
        transport = UdpTransport((LOOPBACK, port))
        protocol = GroundProtocol(law.step, law.reset, key=key, declaration=law.declaration)
        bound = transport.local_address
        print(f"ground: law {law.name} listening on udp:{bound[0]}:{bound[1]}", flush=True)
        profiler = None
        if args.profile:
            import cProfile

            profiler = cProfile.Profile()
            profiler.enable()
        try:
            reason = serve(transport, protocol, stop, idle_timeout_s=args.idle_timeout,
                           keep_serving=args.keep_serving)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            raise HarnessError(f"control law {law.name} failed: {exc}") from None
        finally:
            transport.close()
            if profiler is not None:
                profiler.disable()
                profiler.dump_stats(args.profile)
    if protocol.fault is not None:
        print(f"ground: {protocol.fault}", file=sys.stderr, flush=True)
    stats = protocol.stats
    dropped = protocol.parser.stats.dropped_by_signing
    print(f"ground: {reason}; {stats.frames} frames, {stats.answered_again} answered again, "
          f"{stats.ignored} stale, {dropped} dropped by signing, {stats.refused} starts "
          f"refused, {stats.foreign} messages from strangers", file=sys.stderr, flush=True)
    return 0


def run_kept_ground(port: int) -> int:
    """`harness ground --runs-from-stdin`: `harness.ground.process.serve_runs` on `port`."""
    from harness.core.interrupt import StopOnSignals
    from harness.ground.process import serve_runs
    from harness.link.transport import LOOPBACK, UdpTransport

    with StopOnSignals() as stop:
        transport = UdpTransport((LOOPBACK, port))
        bound = transport.local_address
        print(f"ground: kept, listening on udp:{bound[0]}:{bound[1]}", flush=True)
        try:
            reason, runs = serve_runs(transport, stop, sys.stdin.fileno())
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            raise HarnessError(f"control law failed: {exc}") from None
        finally:
            transport.close()
    print(f"ground: {reason}; {runs} runs served", file=sys.stderr, flush=True)
    return 0


def run_bench(args: argparse.Namespace) -> int:
    if args.name is not None:
        from harness.bench.entry import main as bench_legs

        return bench_legs(args)
    from harness.bench.link import main as bench_main

    if args.seconds is None:
        args.seconds = 60.0
    return bench_main(args)
