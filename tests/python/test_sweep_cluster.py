"""The sweep's Dask cluster (issue 24, items 5 and 10): TLS on the local cluster and on a real
one (``dask scheduler`` and ``dask worker`` processes started here on 127.0.0.1), a killed
worker survived, a killed scheduler or a cluster without workers reported in one line (exit 2,
the resume hint), workers without this crane_servo refused by name, results released once
written, Ctrl-C in one line. Every wait is bounded; every process is killed in a finally."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import sysconfig
import threading
import time
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from crane_servo.experiments.sweep.runner import run_sweep
from crane_servo.experiments.sweep.spec import load_spec

DASK = Path(sys.executable).parent / "dask"  # the venv's own dask CLI

#: 360 scenarios in 12 chunks of 30: a chunk takes ~0.2 s on a quiet machine, long enough to
#: kill a server between two progress lines, short enough for tests well under a minute
SPEC = """
[sweep]
name = "cluster"
samples = 360
plan = "lhs"
seed = 11
chunk = 30

[parameters.mass_kg]
dist = "uniform"
low = 0.6
high = 1.2
"""


def _spec_file(tmp_path: Path) -> Path:
    path = tmp_path / "cluster.toml"
    path.write_text(SPEC)
    return path


def _credentials(folder: Path) -> dict[str, str]:
    """A CA, certificate and key (one self-signed pair for every role, as Dask's temporary
    credentials are) written to PEM files."""
    from distributed import Security

    sec = Security.temporary()
    files = {"ca": sec.tls_ca_file, "cert": sec.tls_client_cert, "key": sec.tls_client_key}
    paths = {}
    for name, text in files.items():
        paths[name] = str(folder / f"{name}.pem")
        Path(paths[name]).write_text(text)
    return paths


def _tls_flags(creds: dict[str, str]) -> list[str]:
    return ["--tls-ca-file", creds["ca"], "--tls-cert", creds["cert"], "--tls-key", creds["key"]]


class Processes:
    """The servers a test starts; all killed at the end."""

    def __init__(self, folder: Path) -> None:
        self.folder, self.procs = folder, []
        self.named: dict[str, Any] = {}

    def start(self, name: str, args: list[str], env: dict[str, str] | None = None) -> Any:
        log = open(self.folder / f"{name}.log", "w")
        env = {**(os.environ if env is None else env), "PYTHONFAULTHANDLER": "1"}
        proc = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=env,
                                stdin=subprocess.DEVNULL)
        self.procs.append(proc)
        self.named[name] = proc
        return proc

    def scheduler(self, name: str, creds: dict[str, str]) -> str:
        """A TLS ``dask scheduler`` on a free loopback port; its address."""
        assert DASK.exists(), f"{DASK}: the dask CLI is missing"
        info = self.folder / f"{name}.json"
        self.start(name, [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0",
                          "--protocol", "tls", "--no-dashboard", "--scheduler-file",
                          str(info), *_tls_flags(creds)])
        deadline = time.monotonic() + 30
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert info.exists(), (self.folder / f"{name}.log").read_text()
        time.sleep(0.2)  # the file is written whole before the scheduler serves; be safe
        return json.loads(info.read_text())["address"]

    def worker(self, name: str, address: str, creds: dict[str, str],
               command: list[str] | None = None, env: dict[str, str] | None = None) -> Any:
        """A one-thread ``dask worker`` without a nanny (killing it kills the worker)."""
        return self.start(name, [*(command or [str(DASK), "worker"]), address, "--nthreads",
                                 "1", "--no-nanny", "--host", "127.0.0.1", "--no-dashboard",
                                 "--name", name, *_tls_flags(creds)], env)

    def joined(self, name: str, timeout: float = 120.0) -> None:
        """Wait until worker ``name`` has registered with its scheduler (its log says so).

        A worker registers 3-10 s after its start here (distributed's imports, the TLS
        handshake); a full test run on a loaded 2-core machine once took over 30 s, so the
        bound is 120 s, and a worker that exits fails at once with its log.
        """
        log = self.folder / f"{name}.log"
        deadline = time.monotonic() + timeout
        proc = self.named[name]
        while "Registered to:" not in log.read_text():
            assert proc.poll() is None, f"worker {name} exited {proc.returncode}: " \
                                        f"{log.read_text()}"
            if time.monotonic() >= deadline:  # where it waits: faulthandler's stacks on SIGABRT
                proc.send_signal(signal.SIGABRT)
                proc.wait(timeout=10)
                raise AssertionError(f"worker {name} did not register in {timeout:g} s: "
                                     f"{log.read_text()[-6000:]}")
            time.sleep(0.1)

    def kill(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=10)


class Sweep:
    """``crane-servo sweep`` as a process whose stderr is read as it comes."""

    def __init__(self, args: list[str], env: dict[str, str] | None = None,
                 new_session: bool = False) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "crane_servo.cli", "sweep", *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env=env, stdin=subprocess.DEVNULL,
                                     start_new_session=new_session)
        self.err: list[str] = []
        self.reader = threading.Thread(target=lambda: self.err.extend(self.proc.stderr),
                                       daemon=True)
        self.reader.start()

    def wait_for(self, text: str, timeout: float = 40.0) -> None:
        deadline = time.monotonic() + timeout
        while not any(text in line for line in list(self.err)):
            assert self.proc.poll() is None, f"sweep ended early: {''.join(self.err)}"
            assert time.monotonic() < deadline, f"no {text!r} in {''.join(self.err)}"
            time.sleep(0.02)

    def finish(self, timeout: float = 60.0) -> tuple[int, str, list[str]]:
        """Exit code, stdout, and the stderr lines that are not progress lines."""
        try:
            out = self.proc.stdout.read() if self.proc.wait(timeout=timeout) is not None else ""
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self.reader.join(timeout=10)
        return self.proc.returncode, out, [line.rstrip("\n") for line in self.err
                                          if line.strip() and not line.startswith("  sweep ")]


def _tls_env(creds: dict[str, str]) -> dict[str, str]:
    """The client's credentials through Dask's own configuration (environment variables)."""
    return {**os.environ, "DASK_DISTRIBUTED__COMM__REQUIRE_ENCRYPTION": "True",
            "DASK_DISTRIBUTED__COMM__TLS__CA_FILE": creds["ca"],
            "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": creds["cert"],
            "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": creds["key"]}


def test_a_real_cluster_survives_a_lost_worker_reports_a_lost_scheduler_and_resumes(
        tmp_path) -> None:
    creds = _credentials(tmp_path)
    spec, out = _spec_file(tmp_path), tmp_path / "out"
    procs = Processes(tmp_path)
    try:
        address = procs.scheduler("scheduler", creds)
        w1 = procs.worker("w1", address, creds)
        procs.worker("w2", address, creds)
        sweep = Sweep([str(spec), "--out", str(out), "--scheduler", address, "--worst", "0"],
                      env=_tls_env(creds))
        sweep.wait_for(" 2/12 chunks")
        w1.kill()
        w1.wait(timeout=10)
        sweep.wait_for(" 5/12 chunks")  # w2 alone carries on
        procs.procs[0].kill()  # the scheduler
        code, _, err = sweep.finish(timeout=40)
        kept = len(list((out / "parts").glob("chunk-*.parquet")))
        assert code == 2, err
        assert err == [f"crane-servo: error: lost the Dask scheduler {address}; {kept} of 12 "
                       f"chunks are kept in {out / 'parts'}: run the same command again to "
                       f"resume"]
        assert 5 <= kept < 12
    finally:
        procs.kill()
    # the same command, here in this process (the options' TLS is tried below), resumes
    code, text, err = Sweep([str(spec), "--out", str(out), "--worst", "0", "--workers",
                             "0"]).finish(timeout=60)
    assert code == 0 and err == [], err
    assert f"{12 - kept} chunks run, {kept} resumed from disk" in text
    run_sweep(load_spec(spec), tmp_path / "fresh", workers=0)
    got = pq.read_table(out / "results.parquet").drop_columns(["seconds"])
    ref = pq.read_table(tmp_path / "fresh" / "parts").sort_by("index").drop_columns(["seconds"])
    assert got.equals(ref)  # every figure of every scenario (the wall times aside)


def _without_crane_servo(folder: Path) -> Path:
    """A site folder holding every package of this venv but crane_servo (a worker host where
    it is not installed)."""
    site = Path(sysconfig.get_paths()["purelib"])
    folder.mkdir()
    for entry in site.iterdir():
        if not entry.name.startswith("crane_servo"):
            (folder / entry.name).symlink_to(entry)
    return folder


def test_workers_without_this_crane_servo_are_refused_and_a_cluster_without_workers_stops(
        tmp_path) -> None:
    creds = _credentials(tmp_path)
    spec, out = _spec_file(tmp_path), tmp_path / "out"
    other = tmp_path / "other" / "crane_servo"
    other.mkdir(parents=True)
    (other / "__init__.py").write_text('__version__ = "0.0.0"\n')
    bare = _without_crane_servo(tmp_path / "bare")
    extra = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
             if p and not (Path(p) / "crane_servo").exists()]  # e.g. a test-only site folder
    procs = Processes(tmp_path)
    try:
        address = procs.scheduler("scheduler", creds)
        missing = procs.worker("missing", address, creds,
                               [sys.executable, "-S", "-m", "distributed.cli.dask_worker"],
                               {**os.environ, "PYTHONPATH": os.pathsep.join([str(bare), *extra])})
        older = procs.worker("older", address, creds,
                             env={**os.environ, "PYTHONPATH": os.pathsep.join(
                                 [str(other.parent), *os.environ.get("PYTHONPATH", "").split(
                                     os.pathsep)])})
        for name in ("missing", "older"):  # no other: the unfixed sweep waited forever
            procs.joined(name)
        t0 = time.monotonic()
        code, _, err = Sweep([str(spec), "--out", str(out), "--scheduler", address],
                             env=_tls_env(creds)).finish(timeout=60)
        assert code == 2 and len(err) == 1, err
        assert err[0].startswith("crane-servo: error: refused: worker tls://127.0.0.1:")
        assert "cannot import crane_servo (No module named 'crane_servo')" in err[0]
        assert "has crane_servo 0.0.0" in err[0] and err[0].count("worker tls://") == 2
        assert time.monotonic() - t0 < 30 and not out.exists()  # nothing ran, nothing written
        for proc in (missing, older):
            proc.kill()
            proc.wait(timeout=10)
        # the only worker dies during the sweep: one line after --worker-wait, not forever
        last = procs.worker("last", address, creds)  # has this crane_servo
        sweep = Sweep([str(spec), "--out", str(out), "--scheduler", address, "--worker-wait",
                       "3", *_tls_flags(creds)])
        sweep.wait_for(" 1/12 chunks")
        last.kill()
        t0 = time.monotonic()
        code, _, err = sweep.finish(timeout=30)
        assert code == 2 and len(err) == 1, err
        assert err[0].startswith(f"crane-servo: error: no Dask worker left on {address} for "
                                 f"3 s; ") and err[0].endswith("run the same command again "
                                                               "to resume")
        assert time.monotonic() - t0 < 3 + 10  # the wait, the poll, the client's close
    finally:
        procs.kill()


ATTACK = """
import sys
from distributed import Client, Security, rpc
from distributed.utils import sync
ran = []
for address in sys.argv[1:]:
    host = address.split("://", 1)[1]
    for scheme, security in (("tcp", None), ("tls", Security.temporary())):
        try:
            if address == sys.argv[1]:
                with Client(f"{scheme}://{host}", timeout="2s", security=security) as c:
                    ran.append((address, c.run(lambda: 1)))
            else:
                from distributed.comm import connect
                import asyncio
                comm = asyncio.run(asyncio.wait_for(connect(
                    f"{scheme}://{host}", timeout="2s",
                    **(security.get_connection_args("client") if security else {})), 5))
                ran.append((address, "connected"))
        except Exception:
            pass
print(ran)
"""


def test_the_local_cluster_admits_no_other_process(tmp_path) -> None:
    # another local process, without the sweep's credentials, tries the scheduler (plain TCP,
    # and TLS with credentials of its own) and each worker, while the sweep runs
    from distributed import default_client

    spec = load_spec(_spec_file(tmp_path)).with_samples(40).with_chunk(10)
    seen: list[str] = []

    def progress(done: int, total: int) -> None:
        if done == 1:
            client = default_client()
            addresses = [client.scheduler.address, *client.scheduler_info()["workers"]]
            seen.extend(addresses)
            seen.append(subprocess.run([sys.executable, "-c", ATTACK, *addresses],
                                       capture_output=True, text=True, timeout=60).stdout)

    run = run_sweep(spec, tmp_path / "out", workers=2, progress=progress)
    assert run.complete and len(seen) == 4  # the scheduler, two workers, what the other got
    assert seen[3].strip() == "[]"  # it neither ran code nor connected anywhere
    assert all(a.startswith("tls://127.0.0.1:") for a in seen[:3])


def test_each_result_is_released_once_written(tmp_path) -> None:
    from distributed import default_client

    spec = load_spec(_spec_file(tmp_path)).with_samples(80).with_chunk(10)
    held: list[int] = []

    def progress(done: int, total: int) -> None:
        deadline = time.monotonic() + 3  # a release reaches the worker through the scheduler
        while done:
            counts = default_client().run(lambda dask_worker: len(dask_worker.data))
            if done < total or sum(counts.values()) <= 1 or time.monotonic() > deadline:
                held.append(sum(counts.values()))
                return
            time.sleep(0.05)

    assert run_sweep(spec, tmp_path / "out", workers=1, progress=progress).complete
    assert len(held) == 8
    # at the last chunk's progress only that chunk (being written) is held: every one written
    # before was released (before the fix: all 8, so a lost worker's were recomputed)
    assert held[-1] == 1, held


def test_ctrl_c_prints_one_line(tmp_path, default_dispositions) -> None:
    out = tmp_path / "out"
    with default_dispositions():  # the child gets a terminal's Ctrl-C
        sweep = Sweep([str(_spec_file(tmp_path)), "--out", str(out), "--workers", "2"],
                      new_session=True)
    try:
        sweep.wait_for(" 1/12 chunks", timeout=60)
        os.killpg(sweep.proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    finally:
        code, text, err = sweep.finish(timeout=40)
    assert code == 130
    assert err == [f"interrupted: the finished chunks are kept in {out}/parts; run the same "
                   f"command again to resume"]
    assert text.strip().splitlines()[-1].startswith("sweep cluster: 360 scenarios")


def test_tls_options_are_checked_before_anything_runs(tmp_path, capsys) -> None:
    from crane_servo.cli import main

    creds = _credentials(tmp_path)
    spec, out = str(_spec_file(tmp_path)), str(tmp_path / "out")
    cases = [
        (["--scheduler", "tls://127.0.0.1:1", "--tls-cert", creds["cert"]],
         "--tls-ca-file and --tls-cert go together (--tls-key unless the key is in the "
         "--tls-cert file)"),
        (["--scheduler", "tls://127.0.0.1:1", *_tls_flags(creds)[:4], "--tls-key",
          str(tmp_path / "nope.pem")], f"--tls-key {tmp_path / 'nope.pem'}: not a readable file"),
        (["--scheduler", "tcp://127.0.0.1:1", *_tls_flags(creds)],
         "--tls-ca-file, --tls-cert and --tls-key go with a --scheduler tls://HOST:PORT"),
        (["--worker-wait", "inf"], "--worker-wait must be a number of seconds > 0, got inf"),
    ]
    for extra, message in cases:
        assert main(["sweep", spec, "--out", out, *extra]) == 2
        assert capsys.readouterr().err.strip() == f"crane-servo: error: {message}"
    assert not (tmp_path / "out").exists()
