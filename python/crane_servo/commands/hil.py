"""``crane-servo hil``: the firmware controls the simulated crane over a serial link."""

from __future__ import annotations

import argparse
import dataclasses

from .progress import Progress

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from ..design.gains import design
    from ..experiments import hil
    from ..experiments.paper import paper_scenarios
    from ..links.serial.pacing import Lockstep, RealTime, link_occupancy

    gains = design()
    scenario = next(s for s in paper_scenarios() if s.name == "swing_control")
    if args.trips is not None:
        from ..model.trips import paper_trips
        scenario = dataclasses.replace(
            scenario, trips=tuple(paper_trips(gains.trajectories))[: args.trips])
    config = scenario.controller_config(gains)
    # QEMU's UART moves a byte per main-loop turn, and the loop waits for socket traffic:
    # round trips of ~50 ms, ~4 ms with an idle 0x00 every 0.5 ms while waiting (``kick``);
    # so its retransmission timeout is longer than a pty's
    qemu = args.port is None and args.firmware.startswith("mps2")
    timeout = (args.timeout_ms if args.timeout_ms is not None else 200.0 if qemu else 5.0) / 1e3

    def one(realtime: bool) -> "hil.HilResult":
        from ..experiments.hil_launch import LaunchInfo

        pacing = RealTime(config.ts) if realtime else Lockstep(timeout, args.retries)
        info = LaunchInfo()
        with hil.open_target(args.firmware, config, gains.crane.resolution, port=args.port,
                             build_root=args.build_root, baudrate=args.baud,
                             info=info) as port:
            return hil.run_hil(gains, scenario, port, pacing,
                               target=args.port or args.firmware, progress=Progress(),
                               kick=5e-4 if qemu else None, pids=[info.pid])

    if args.bench:
        lock, real = one(False), one(True)
        per = hil.frame_bytes_per_sample()
        lat = real.stats.latency
        print(f"hil bench, firmware {args.port or args.firmware}, {len(lock.run.trace)} samples")
        print(f"lockstep: {lock.wall_s:.2f} s wall ({len(lock.run.trace) / lock.wall_s:.0f} "
              f"samples/s), max |du| vs in-process "
              f"{max(lock.comparison['u_x'].max_abs, lock.comparison['u_l'].max_abs):.3g} V")
        print(f"real time (Ts = {config.ts * 1e3:g} ms): round trip p50 {lat.p50 * 1e6:.0f} us, "
              f"p99 {lat.p99 * 1e6:.0f} us, max {lat.max * 1e6:.0f} us; deadline misses "
              f"{real.stats.deadline_misses}, late sends {real.stats.late_sends}; "
              f"{real.scheduling}")
        print(f"link occupancy, {per} bytes per sample x 8 bits / Ts: "
              f"{link_occupancy(per, config.ts, 115200):.1%} at 115200 baud, "
              f"{link_occupancy(per, config.ts, 1_000_000):.1%} at 1000000 baud "
              f"(8N1 framing, 10 bits: {link_occupancy(per, config.ts, 115200, 10):.1%}, "
              f"{link_occupancy(per, config.ts, 1_000_000, 10):.1%})")
        return 0 if lock.identical and lock.error is None and real.error is None else 1
    result = one(args.realtime)
    for line in hil.hil_lines(result, config.ts):
        print(line)
    if args.out:
        print(f"wrote {hil.write_hil_outputs(result, gains, args.out)}/")
    if result.error is not None:
        return 1
    return 0 if args.realtime or result.identical else 1


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``hil`` to the command line."""
    p = sub.add_parser("hil", help="hardware in the loop: the firmware controls the simulated "
                       "crane over a serial link; compared with the in-process run")
    p.add_argument("--firmware", choices=("host", "mps2-an386", "mps2-an385", "python"),
                   default="host", help="the board: host firmware on a pty, a QEMU image on "
                   "a socket, or the in-process Python board (default host)")
    p.add_argument("--port", default=None, metavar="URL",
                   help="use the board on this port (/dev/ttyUSB0, socket://HOST:PORT, a "
                   "pty path) instead of starting one")
    p.add_argument("--baud", type=int, default=1_000_000, help="line rate of --port")
    p.add_argument("--realtime", action="store_true",
                   help="pace at Ts on a monotonic clock (default: lockstep)")
    p.add_argument("--out", default=None, help="write summary.json, traces, comparison here")
    p.add_argument("--trips", type=int, default=None, choices=(1, 2, 3, 4),
                   help="only the first N of the paper's four trips")
    p.add_argument("--timeout-ms", type=float, default=None,
                   help="lockstep: retransmit a measurement after this long (default 5, "
                   "QEMU 200)")
    p.add_argument("--retries", type=int, default=20,
                   help="lockstep: retransmissions before the link is given up (default 20)")
    p.add_argument("--build-root", default=None,
                   help="firmware build folders <root>/fw-<image> (default <source>/build)")
    p.add_argument("--bench", action="store_true",
                   help="print lockstep wall time, real-time latency and deadline misses, "
                   "link occupancy at 115200 and 1000000 baud")
    p.set_defaults(func=_run)
