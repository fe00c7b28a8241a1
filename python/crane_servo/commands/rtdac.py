"""``crane-servo rtdac``: the controller on the PC drives the crane through an RT-DAC/USB2 board;
``crane-servo rtdac-sim``: the simulated board, served over UDP."""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
import threading

from ..errors import ConfigError
from .progress import Progress

__all__ = ["register"]


def _profile(args: argparse.Namespace):  # noqa: ANN202 - Profile, imported late
    from ..links.rtdac.profile import default_profile_path, load_profile
    return load_profile(args.profile or default_profile_path())


def _scenario(args: argparse.Namespace, gains):  # noqa: ANN001, ANN202
    from ..experiments.paper import paper_scenarios
    from ..model.trips import paper_trips

    scenario = next(s for s in paper_scenarios() if s.name == args.run)
    if args.trips is not None:
        scenario = dataclasses.replace(
            scenario, trips=tuple(paper_trips(gains.trajectories))[: args.trips])
    return scenario


def _backend(args: argparse.Namespace, profile):  # noqa: ANN001, ANN202
    from ..links.rtdac.backends import MemoryBackend, UdpBackend, UsbBackend
    from ..links.rtdac.sim_board import paper_board

    if args.backend == "usb":
        return UsbBackend(profile.usb)
    if args.backend == "sim":  # the simulated board in this process
        board = paper_board(profile, realtime=args.realtime)
        board.start_clock()
        backend = MemoryBackend(board.handle)
        backend.name = "sim"
        backend.board = board  # type: ignore[attr-defined]
        return backend
    if args.port is None:
        raise ConfigError("--backend udp needs --port (the board's: crane-servo rtdac-sim "
                          "prints it)")
    timeout = (args.timeout_ms if args.timeout_ms is not None
               else 5.0 if args.realtime else 50.0) / 1e3
    return UdpBackend(args.host, args.port, timeout=timeout, retries=args.retries,
                      local_port=args.local_port)


def _list(profile) -> int:  # noqa: ANN001
    from ..links.rtdac.backends import list_candidates

    found = list_candidates(profile.usb)
    s = profile.usb
    print(f"USB devices that could be the board (profile IDs {s.vendor_id:04x}:"
          f"{s.product_id:04x}, or bulk endpoints 0x{s.out_endpoint:02x} and "
          f"0x{s.in_endpoint:02x}):")
    for c in found:
        print(f"  {c.line}")
    if not found:
        print("  none (is it plugged in and powered? lsusb lists every device)")
    return 0 if found else 1


def _probe(args: argparse.Namespace, profile) -> int:  # noqa: ANN001
    """Identify the board and print the counters a few times; the motors stay at 0."""
    import time

    from ..experiments.rtdac_run import BoardSession
    from ..model.params import paper_trajectories

    t = paper_trajectories()
    session = BoardSession(_backend(args, profile), profile, (t.travel.start, t.hoist.start))
    try:
        info = session.connect()
        print(f"board: {info.as_dict()}")
        for i in range(args.probe):
            y, counts, inputs = session.read()
            switches = ", ".join(profile.active_switches(inputs)) or "none"
            print(f"read {i}: counters x {counts[0]} l {counts[1]} theta {counts[2]} -> "
                  f"x {y[0]:.5f} m, l {y[1]:.5f} m, theta {y[2]:.5f} rad; inputs "
                  f"0x{inputs:08x} (active: {switches})")
            time.sleep(0.2)
    finally:
        error = session.safe_stop()
    if error:
        print(f"THE STOP FRAME WAS NOT WRITTEN OR NOT READ BACK: {error}")
        return 1
    return 0


def _bench(args: argparse.Namespace, profile, gains) -> int:  # noqa: ANN001
    from ..links.rtdac.backends import UdpBackend
    from ..links.rtdac.bench import board_process, codec_rates, udp_exchange
    from ..experiments.rtdac_run import run_rtdac

    rates = codec_rates(profile)
    print(f"codec: {rates['parse_per_s']:,.0f} read frames parsed/s, "
          f"{rates['build_per_s']:,.0f} write frames built/s (goal >= 100,000 each); "
          f"volts -> profile -> frame {rates['volts_to_frame_per_s']:,.0f}/s")
    with board_process(profile, realtime=True) as port:
        ex = udp_exchange(port, profile, n=args.bench_samples)
    print(f"udp loopback exchange (read + write, real-time board, {ex['n']} samples): p50 "
          f"{ex['p50'] * 1e6:.0f} us, p99 {ex['p99'] * 1e6:.0f} us, max {ex['max'] * 1e6:.0f} "
          f"us; read alone p50 {ex['read_p50'] * 1e6:.0f} us, p99 {ex['read_p99'] * 1e6:.0f} "
          f"us (goal p99 <= 1000 us)")
    scenario = _scenario(args, gains)
    with board_process(profile, realtime=True) as port:
        result = run_rtdac(gains, scenario, UdpBackend(port=port, timeout=0.005, retries=3),
                           profile, scalar=args.scalar, realtime=True, progress=Progress())
    t = result.timing.as_dict()
    j, e = t["period_jitter"], t["exchange"]
    print(f"real-time run, {len(result.run.trace)} samples at Ts = 10 ms: late samples "
          f"{t['late_samples']}, period jitter p50 {j['p50_us']} us, p99 {j['p99_us']} us, "
          f"max {j['max_us']} us (goal p99 <= 500 us); exchange p50 {e['p50_us']} us, p99 "
          f"{e['p99_us']} us; {t['scheduling']}; "
          f"{'completed' if result.completed else result.stopped}")
    if args.out:
        from ..experiments.report import staged_folder
        from ..experiments.rtdac_report import write_rtdac_outputs
        with staged_folder(args.out) as stage:
            write_rtdac_outputs(result, gains, profile, stage)
        print(f"wrote {args.out}/ (the real-time run)")
    return 0 if result.completed else 1


def _run(args: argparse.Namespace) -> int:
    from ..design.gains import design
    from ..experiments.report import staged_folder

    profile = _profile(args)
    if args.list:
        return _list(profile)
    if args.probe:
        return _probe(args, profile)
    gains = design()
    if args.bench:
        return _bench(args, profile, gains)
    from ..experiments.rtdac_run import run_rtdac
    from ..experiments.rtdac_report import rtdac_lines, write_rtdac_outputs
    from ..links.stop_signals import SignalGuard

    scenario = _scenario(args, gains)
    backend = _backend(args, profile)
    if args.out is None:
        raise ConfigError("give --out DIR for the run's summary.json and trace")
    with staged_folder(args.out) as stage:
        print(f"rtdac: {scenario.name}, {len(scenario.trips or ()) or 4} trips, backend "
              f"{backend.name}, profile {profile.source}, "
              f"{'real time' if args.realtime else 'lockstep'}")
        try:
            result = run_rtdac(gains, scenario, backend, profile, scalar=args.scalar,
                               realtime=args.realtime, max_samples=args.max_samples,
                               max_tracking_error=args.max_tracking_mm / 1e3,
                               progress=Progress())
        finally:
            board = getattr(backend, "board", None)
            if board is not None:
                board.stop_clock()
        with SignalGuard() as late:  # the motors are stopped: a signal waits for the outputs
            write_rtdac_outputs(result, gains, profile, stage)
    for line in rtdac_lines(result):
        print(line)
    print(f"wrote {args.out}/")
    if late.first is not None:
        print(f"{late.first} came after the run (the motors were stopped): exiting")
        return 1
    return 0 if result.completed else 1


def _sim(args: argparse.Namespace) -> int:
    from ..links.realtime import realtime_section
    from ..links.rtdac.sim_board import BoardFaults, UdpBoardServer, paper_board

    profile = _profile(args)
    faults = BoardFaults(drop=frozenset(args.drop), **_late(args.late), **_pair(
        args.stuck, "stuck_channel", "stuck_from"), **_pair(args.switch, "switch_bit",
                                                            "switch_from"))
    if args.host_timeout_ms is not None and not args.host_timeout_ms > 0:
        raise ConfigError(f"--host-timeout-ms must be > 0, got {args.host_timeout_ms:g}")
    board = paper_board(profile, realtime=args.realtime, faults=faults,
                        host_timeout=None if args.host_timeout_ms is None
                        else args.host_timeout_ms / 1e3)
    client = _address(args.client) if args.client is not None else None
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda s, f: done.set())
    # real time: SCHED_FIFO where permitted; the serving and clock threads inherit it
    with realtime_section(enabled=args.realtime) as rt:
        server = UdpBoardServer(board, args.host, args.port, client=client).start()
        print(f"listening on udp {args.host}:{server.port}", flush=True)
        if args.realtime:
            print(f"real time: {rt.describe()}", file=sys.stderr)
        try:
            done.wait(args.seconds)
        except KeyboardInterrupt:
            pass
        finally:
            server.stop()
    print(f"served {board.reads} reads, {board.samples} samples, {server.sessions} sessions; "
          f"ignored {server.ignored} datagrams from {server.ignored_peers} other peers; "
          f"host-loss timeouts {board.host_losses}", file=sys.stderr)
    return 0


def _address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not host or not 0 < number < 65536:
        raise ConfigError(f"--client wants HOST:PORT (port 1..65535), got {text!r}")
    return host, number


def _late(text: str | None) -> dict[str, float]:
    if text is None:
        return {}
    try:
        start, count, ms = text.split(":")
        return {"late_from": int(start), "late_count": int(count), "late_s": float(ms) / 1e3}
    except ValueError:
        raise ConfigError(f"--late wants FROM:COUNT:MS, got {text!r}") from None


def _pair(text: str | None, a: str, b: str) -> dict[str, int]:
    if text is None:
        return {}
    try:
        x, y = text.split(":")
        return {a: int(x), b: int(y)}
    except ValueError:
        raise ConfigError(f"want N:FROM_SAMPLE, got {text!r}") from None


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rtdac`` and ``rtdac-sim`` to the command line."""
    p = sub.add_parser("rtdac", help="the controller on this PC drives the crane through an "
                       "RT-DAC/USB2 board (usb) or a board served over UDP (udp)")
    p.add_argument("--profile", default=None, metavar="FILE",
                   help="the crane's wiring (default: the packaged INTECO 2-D profile)")
    p.add_argument("--backend", choices=("usb", "udp", "sim"), default="usb",
                   help="usb: the board; udp: a board served over UDP (--port); sim: the "
                   "simulated board in this process (default usb)")
    p.add_argument("--host", default="127.0.0.1", help="udp: the board's address")
    p.add_argument("--port", type=int, default=None, help="udp: the board's port")
    p.add_argument("--realtime", action="store_true",
                   help="pace at Ts on the wall clock (default: lockstep)")
    p.add_argument("--out", default=None, help="write summary.json and the trace here")
    p.add_argument("--scalar", choices=("double", "float", "fixed"), default="double")
    p.add_argument("--run", choices=("swing_control", "no_swing_control"),
                   default="swing_control", help="the paper's run (default swing_control)")
    p.add_argument("--trips", type=int, default=None, choices=(1, 2, 3, 4),
                   help="only the first N of the paper's four trips")
    p.add_argument("--max-samples", type=int, default=None,
                   help="stop (motors at 0) after N samples: a first, short run")
    p.add_argument("--max-tracking-mm", type=float, default=10.0,
                   help="stop when a tracking error exceeds this (default 10 mm)")
    p.add_argument("--timeout-ms", type=float, default=None,
                   help="udp: reply timeout before a retry (default 50, real time 5)")
    p.add_argument("--retries", type=int, default=3, help="udp: retries of one transfer")
    p.add_argument("--local-port", type=int, default=None,
                   help="udp: send from this port (for a board that serves only a named "
                   "client: rtdac-sim --client)")
    p.add_argument("--list", action="store_true",
                   help="list the USB devices that could be the board, and exit")
    p.add_argument("--probe", type=int, default=0, metavar="N",
                   help="identify the board and print its counters N times (motors at 0)")
    p.add_argument("--bench", action="store_true",
                   help="print codec frames/s, UDP exchange p50/p99, and the real-time "
                   "run's jitter and late samples against the simulated board")
    p.add_argument("--bench-samples", type=int, default=2000,
                   help="--bench: exchanges timed (default 2000)")
    p.set_defaults(func=_run)

    s = sub.add_parser("rtdac-sim", help="a simulated RT-DAC/USB2 board with the crane, "
                       "served over UDP")
    s.add_argument("--profile", default=None, metavar="FILE",
                   help="the crane's wiring (default: the packaged INTECO 2-D profile)")
    s.add_argument("--host", default="127.0.0.1", help="address (default 127.0.0.1)")
    s.add_argument("--port", type=int, default=0, help="port (default 0: any, printed)")
    s.add_argument("--realtime", action="store_true",
                   help="advance the crane every Ts on the wall clock (default: one Ts per "
                   "write)")
    s.add_argument("--seconds", type=float, default=None,
                   help="serve this long, then exit (default: until Ctrl-C or SIGTERM)")
    s.add_argument("--drop", type=int, action="append", default=[], metavar="SAMPLE",
                   help="fault: drop the first read reply of this sample (repeatable)")
    s.add_argument("--late", default=None, metavar="FROM:COUNT:MS",
                   help="fault: delay COUNT read replies from sample FROM by MS")
    s.add_argument("--stuck", default=None, metavar="CHANNEL:FROM",
                   help="fault: encoder CHANNEL stops counting at sample FROM")
    s.add_argument("--switch", default=None, metavar="BIT:FROM",
                   help="fault: digital input BIT reads 1 from sample FROM (a limit switch)")
    s.add_argument("--host-timeout-ms", type=float, default=None, metavar="MS",
                   help="model a host-loss watchdog: the PWM widths go to 0 when no write "
                   "frame came for MS (default: none)")
    s.add_argument("--client", default=None, metavar="HOST:PORT",
                   help="serve only this peer (default: the first that sends a request; "
                   "every other peer is ignored and counted)")
    s.set_defaults(func=_sim)
