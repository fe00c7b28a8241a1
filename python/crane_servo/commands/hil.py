"""``crane-servo hil``: the firmware controls the simulated crane over a serial link.

SIGINT, SIGTERM, SIGHUP and SIGQUIT end a run cleanly (:mod:`crane_servo.links.stop_signals`):
the harness stops sending measurements and sends the stop frame (a Reset: the board applies 0 V
at once; its Ack confirms), ``--out`` gets the outputs of the samples run with ``"ended":
"signal SIGTERM"`` in the summary (or nothing, if the signal came before the first sample or
after the run), one line names the signal on stderr, and the exit code is 128 + the signal's
number (130, 143, 129, 131), as ``crane-servo`` exits on signals.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import TYPE_CHECKING, Any

from .progress import Progress

if TYPE_CHECKING:
    from ..types.config import ControllerConfig
    from ..experiments.hil import HilResult
    from ..links.stop_signals import SignalGuard

__all__ = ["register"]


def _mismatch_hint(firmware: str, config: "ControllerConfig", build_root: str | None) -> str:
    """What to flash on a board whose hello carries another configuration's hash."""
    from ..experiments.hil import TARGETS
    from ..target.image_gains import image_dir
    from ..target.images import IMAGES, Image

    target = TARGETS[firmware] if TARGETS[firmware].image else TARGETS["mps2-an386"]
    name = str(target.image)
    elf = Image(IMAGES[name], image_dir(name, config, build_root)).elf
    return (f"flash {elf}, which `crane-servo build-image --firmware {target.name}` builds "
            f"for them")


def _run(args: argparse.Namespace) -> int:
    from ..links.stop_signals import SignalGuard, Signalled

    with SignalGuard() as guard:
        guard.arm()
        try:
            return _hil(args, guard)
        except Signalled as exc:  # outside the loop (build, hello, the reference run)
            _stderr(f"crane-servo: error: hil stopped by {exc.name} outside the run's samples "
                    f"(the board's link was closed or stopped): nothing written")
            return 128 + exc.signum


def _hil(args: argparse.Namespace, guard: "SignalGuard") -> int:
    from ..experiments import hil
    from ..experiments.paper import paper_scenarios
    from ..links.serial.pacing import Lockstep, RealTime, link_occupancy
    from ..target.image_gains import image_config
    from .firmware import firmware_gains

    gains, _ = firmware_gains(None)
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

    hint = _mismatch_hint(args.firmware, config, args.build_root)
    images: list[Any] = []

    def one(realtime: bool) -> "hil.HilResult":
        from ..experiments.hil_launch import LaunchInfo

        pacing = RealTime(config.ts) if realtime else Lockstep(timeout, args.retries)
        info = LaunchInfo()
        with hil.open_target(args.firmware, gains, config, port=args.port,
                             build_root=args.build_root, baudrate=args.baud, info=info,
                             notify=_stderr) as port:
            images.append(info.image)
            ran = image_config(info.image) if info.image is not None else config
            return hil.run_hil(gains, scenario, port, pacing,
                               target=args.port or args.firmware, progress=Progress(),
                               kick=5e-4 if qemu else None, pids=[info.pid], config=ran,
                               mismatch_hint=hint)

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
        signalled = _signalled(lock) or _signalled(real)
        if signalled:
            return signalled
        return 0 if lock.identical and lock.error is None and real.error is None else 1
    result = one(args.realtime)
    guard.hold()  # the board is stopped: a signal now waits until the outputs are written
    for line in hil.hil_lines(result, config.ts):
        print(line)
    if args.out:
        from ..experiments.report import staged_folder

        with staged_folder(args.out) as stage:  # all of it or nothing
            hil.write_hil_outputs(result, gains, stage, images[-1])
        print(f"wrote {args.out}/")
    signalled = _signalled(result)
    if signalled:
        return signalled
    if guard.first is not None:
        _stderr(f"crane-servo: error: {guard.first} after the run: its outputs are complete")
        return 128 + guard.received[0]
    if result.error is not None:
        return 1
    return 0 if args.realtime or result.identical else 1


def _signalled(result: "HilResult") -> int:
    """For a run a signal ended: say so in one line, return 128 + its number (else 0)."""
    import signal

    if not result.ended.startswith("signal "):
        return 0
    name = result.ended.split()[1]
    _stderr(f"crane-servo: error: hil {result.error}; stop frame {result.stop}")
    return 128 + int(signal.Signals[name])


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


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
                   help="firmware images <root>/fw-<image>/<config hash>, built once per "
                   "configuration (default <source>/build)")
    p.add_argument("--bench", action="store_true",
                   help="print lockstep wall time, real-time latency and deadline misses, "
                   "link occupancy at 115200 and 1000000 baud")
    p.set_defaults(func=_run)
