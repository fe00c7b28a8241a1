"""Starting and stopping the firmware of a HIL run: the host build on a pty, QEMU on a socket.

:func:`launch` starts a built image (:func:`crane_servo.target.image_gains.image_for`: the
image of a configuration, built on demand) in HIL mode and yields the open port:

- host (``posix-float``): ``crane_servo_fw --hil --link pty``; the firmware opens a pty and
  prints the slave's path on one line of stdout (``firmware_sim/README.md``), which the
  harness opens with :func:`~crane_servo.links.serial.transport.open_port`;
- Cortex-M images: ``qemu-system-arm -M <machine> ... -serial
  tcp:127.0.0.1:PORT,server=on,wait=on`` with the semihosting argument ``--hil`` (the UART is
  the link, text goes through semihosting); the harness connects to
  ``socket://127.0.0.1:PORT`` (listening on 127.0.0.1 only).

Every wait is bounded; on the way out the port is closed (the host firmware sees the hang-up
and exits; QEMU is terminated: a UART has no hang-up), the process is awaited, then
terminated and killed if it lingers. The firmware's text
output is kept in a temporary file; :class:`LaunchError` quotes its end.
"""

from __future__ import annotations

import contextlib
import os
import select
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Iterator

from ..errors import CraneServoError
from ..links.serial.transport import SerialLike, open_port
from ..target.images import Image
from ..target.tools import require_tool

__all__ = ["LaunchError", "LaunchInfo", "launch", "host_command", "qemu_hil_command", "free_port"]

#: How long a started firmware may take to offer its link [s].
START_TIMEOUT = 20.0
#: How long it may take to exit after the link closed [s].
STOP_TIMEOUT = 5.0


class LaunchError(CraneServoError):
    """The firmware could not be built, started, or did not offer its link in time."""


def host_command(elf: str | Path) -> list[str]:
    """The host firmware in HIL mode on a pty whose path it prints on stdout."""
    return [str(Path(elf).resolve()), "--hil", "--link", "pty"]


def qemu_hil_command(elf: str | Path, machine: str, port: int, icount: bool = True,
                     qemu: str = "qemu-system-arm") -> list[str]:
    """QEMU running ``elf`` in HIL mode, its first UART a TCP server on 127.0.0.1:``port``."""
    cmd = [qemu, "-M", machine, "-nographic", "-monitor", "none",
           "-semihosting-config", "enable=on,target=native,arg=crane_servo_fw,arg=--hil",
           "-serial", f"tcp:127.0.0.1:{port},server=on,wait=on",
           "-kernel", str(Path(elf).resolve())]
    if icount:
        cmd += ["-icount", "shift=0"]
    return cmd


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (the OS's choice)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _log_tail(log: IO[bytes], n: int = 1500) -> str:
    log.flush()
    log.seek(0)
    text = log.read().decode(errors="replace")
    return text[-n:].strip() or "(no output)"


def _read_line(proc: subprocess.Popen[bytes], timeout: float) -> str:
    """The first line of ``proc``'s stdout, within ``timeout``."""
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    buf = b""
    deadline = time.monotonic() + timeout
    while b"\n" not in buf:
        left = deadline - time.monotonic()
        if left <= 0 or proc.poll() is not None:
            break
        ready, _, _ = select.select([fd], [], [], min(left, 0.1))
        if ready:
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            buf += chunk
    return buf.split(b"\n", 1)[0].decode(errors="replace").strip() if b"\n" in buf else ""


def _stop(proc: subprocess.Popen[bytes]) -> int | None:
    try:
        return proc.wait(timeout=STOP_TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.terminate()
        try:
            return proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            return proc.wait(timeout=2.0)


@dataclass
class LaunchInfo:
    """What a :func:`launch` ran, and how it ended."""

    #: The image started (its ``gains.json`` is the configuration it runs), None before.
    image: Image | None = None
    command: list[str] = field(default_factory=list)
    #: The process id while it runs (real-time scheduling of a paced run), 0 before.
    pid: int = 0
    status: int | None = None
    log: str = ""


@contextlib.contextmanager
def launch(image: Image, icount: bool = True,
           info: "LaunchInfo | None" = None) -> Iterator[SerialLike]:
    """Start ``image`` in HIL mode; yield its open port.

    Parameters
    ----------
    image : Image
        A built image (:func:`crane_servo.target.image_gains.image_for`).
    icount : bool
        QEMU with ``-icount shift=0`` (deterministic virtual time).
    info : LaunchInfo, optional
        Filled on the way out: the command, its exit status and the end of its output.

    Raises
    ------
    LaunchError
        If the firmware does not offer its link within :data:`START_TIMEOUT`.
    """
    spec = image.spec
    if info is not None:
        info.image = image
    with tempfile.TemporaryFile() as log:
        if spec.cross:
            tcp = free_port()
            cmd = qemu_hil_command(image.elf, str(spec.machine), tcp, icount,
                                   require_tool("qemu-system-arm"))
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=log)
            if info is not None:
                info.pid = proc.pid
            url = f"socket://127.0.0.1:{tcp}"
        else:
            cmd = host_command(image.elf)
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                    stderr=log)
            if info is not None:
                info.pid = proc.pid
            url = _read_line(proc, START_TIMEOUT)
            if not url:
                _stop(proc)
                raise LaunchError(f"{' '.join(cmd)} printed no pty path within "
                                  f"{START_TIMEOUT:g} s: {_log_tail(log)}")
        port: SerialLike | None = None
        try:
            try:
                port = open_port(url, connect_timeout=START_TIMEOUT)
            except CraneServoError as exc:
                raise LaunchError(f"{' '.join(cmd)}: {exc}; firmware says: "
                                  f"{_log_tail(log)}") from None
            yield port
        finally:
            if port is not None:
                with contextlib.suppress(Exception):
                    port.close()
            if spec.cross:
                proc.terminate()  # QEMU: the board's power; a UART has no hang-up to see
            status = _stop(proc)
            if proc.stdout is not None:
                proc.stdout.close()
            if info is not None:
                info.command, info.status, info.log = cmd, status, _log_tail(log, 4000)
