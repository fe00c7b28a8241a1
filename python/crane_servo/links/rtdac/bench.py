"""Benchmarks of the RT-DAC path: UDP exchange latency, the real-time run, the codec.

The simulated board runs in its own process (``crane-servo rtdac-sim``, as a bridge PC
would), so its work does not share the harness's interpreter.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time
from typing import Iterator

import numpy as np

from ...errors import TransportError
from ..realtime import realtime_section
from .backends import UdpBackend
from .codec import LOGIC_0103_CONFIG, ReadFrame, encode_read, encode_write
from .profile import Profile

__all__ = ["board_process", "udp_exchange", "codec_rates"]


@contextlib.contextmanager
def board_process(profile: Profile, realtime: bool = False,
                  extra: tuple[str, ...] = ()) -> Iterator[int]:
    """Start ``crane-servo rtdac-sim`` on 127.0.0.1 (ephemeral port); yield the port; stop it.

    Raises
    ------
    TransportError
        If the board does not report its port within 30 s.
    """
    cmd = [sys.executable, "-m", "crane_servo", "rtdac-sim", "--profile", profile.source,
           "--port", "0", *(["--realtime"] if realtime else []), *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))
    try:
        port = _port_line(proc)
        yield port
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def _port_line(proc: subprocess.Popen) -> int:
    """The port of the board's ``listening on udp HOST:PORT`` line (bounded: 30 s)."""
    import selectors

    assert proc.stdout is not None
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        if not sel.select(timeout=max(0.0, deadline - time.monotonic())):
            break
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith("listening on udp "):
            return int(line.split(":")[-1].split()[0])
    err = proc.stderr.read() if proc.poll() is not None and proc.stderr else ""
    raise TransportError(f"the simulated board did not start: {err.strip()[-300:]}")


def udp_exchange(port: int, profile: Profile, n: int = 2000) -> dict[str, float]:
    """Time ``n`` samples' exchanges (read + write of a 0 V frame) with the board on ``port``.

    Returns p50 / p99 / max [s] of the whole exchange and of the read alone.
    """
    backend = UdpBackend(port=port, timeout=0.2, retries=2)
    frame = encode_write(profile.base_command())
    both, reads = [], []
    backend.open()
    try:
        with realtime_section():  # as the real-time loop runs (SCHED_FIFO where permitted)
            _exchanges(backend, frame, n, both, reads)
    finally:
        backend.close()
    a, r = np.asarray(both), np.asarray(reads)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max()), "read_p50": float(np.percentile(r, 50)),
            "read_p99": float(np.percentile(r, 99)), "n": n}


def _exchanges(backend: UdpBackend, frame: bytes, n: int, both: list[float],
               reads: list[float]) -> None:
    for _ in range(n):
        t0 = time.perf_counter()
        backend.read()
        t1 = time.perf_counter()
        backend.write(frame)
        t2 = time.perf_counter()
        both.append(t2 - t0)
        reads.append(t1 - t0)


def codec_rates(profile: Profile, seconds: float = 0.5) -> dict[str, float]:
    """Frames per second of the codec: parse a read frame (and read its counters and
    inputs), build a write frame from a typed command (a new one each time); and the
    loop's whole write path, volts -> profile -> command -> bytes."""
    data = encode_read(application="CRANE", config=LOGIC_0103_CONFIG,
                       encoder_counts=[0xFFFFFF00 + i for i in range(8)])
    base = profile.base_command()
    volts = np.linspace(-23.0, 23.0, 1000).tolist()  # Python floats, as the loop passes them
    commands = [profile.command(base, (v, -v)) for v in volts]

    def rate(body) -> float:  # noqa: ANN001 - one pass over 1000 items
        n, t0 = 0, time.perf_counter()
        while True:
            body()
            n += 1000
            if time.perf_counter() - t0 > seconds:
                return n / (time.perf_counter() - t0)

    def parse() -> None:
        for _ in range(1000):
            f = ReadFrame.parse(data)
            f.encoder_counts
            f.dio_input

    def build() -> None:
        for c in commands:
            encode_write(c)

    def from_volts() -> None:
        for v in volts:
            encode_write(profile.command(base, (v, -v)))

    return {"parse_per_s": rate(parse), "build_per_s": rate(build),
            "volts_to_frame_per_s": rate(from_volts)}
