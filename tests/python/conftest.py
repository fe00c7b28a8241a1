"""Shared fixtures: the paper's design, one recorded closed-loop measurement stream, and the
checks that the tools a test needs are installed (a missing tool fails, it never skips).

A skip anywhere in this suite (a test's, or a whole module's) is turned into a failure, so a
run without skips is the only passing run: what is not installed must be installed
(`make system`, `make install`), not silently left out. Expected failures (xfail) stay as
they are.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import shutil
import signal
from types import ModuleType
from typing import Callable, ContextManager, Generator, Iterator

import pytest
from hypothesis import HealthCheck, settings

from crane_servo.design.gains import Gains, design

# Property tests (test_properties.py): the same inputs on every run, a bounded number of
# them, no per-example deadline (a shared 2-core machine has slow moments).
settings.register_profile("crane_servo", derandomize=True, max_examples=150, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.function_scoped_fixture])
# A longer random search: CRANE_SERVO_HYPOTHESIS=long pytest tests/python/test_properties.py
settings.register_profile("long", max_examples=5000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.function_scoped_fixture])
settings.load_profile(os.environ.get("CRANE_SERVO_HYPOTHESIS", "crane_servo"))


def _require_tool(name: str) -> str:
    """Return the path of the executable ``name``, or fail the test naming it."""
    path = shutil.which(name)
    if path is None:
        pytest.fail(f"{name} is not installed (`make system` installs it); a test that needs "
                    f"a missing tool fails, it is not skipped", pytrace=False)
    return path


def _require_module(name: str) -> ModuleType:
    """Import the Python module ``name``, or fail the test naming it."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        pytest.fail(f"Python module {name} is not installed ({exc}); `make install` installs "
                    f"the test dependencies into .venv", pytrace=False)


def _no_skip(report: pytest.TestReport | pytest.CollectReport) -> None:
    if report.skipped and not hasattr(report, "wasxfail"):
        reason = report.longrepr[-1] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped, and a skip is a failure in this suite: {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Generator:
    outcome = yield
    _no_skip(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector: pytest.Collector) -> Generator:
    outcome = yield
    _no_skip(outcome.get_result())


@pytest.fixture(scope="session")
def require_tool() -> Callable[[str], str]:
    """``require_tool("g++")`` returns the tool's path or fails the test (never a skip)."""
    return _require_tool


@pytest.fixture(scope="session")
def require_module() -> Callable[[str], ModuleType]:
    """``require_module("matplotlib")`` imports it or fails the test (never a skip)."""
    return _require_module


@pytest.fixture(scope="session")
def gains() -> Gains:
    return design()


@pytest.fixture(scope="session")
def paper_runs(gains):
    """The paper's experiment (library, double): ``{"swing_control": Run, "no_swing_control": Run}``."""
    from crane_servo.experiments.paper import paper_experiment

    return paper_experiment(gains, backend="library", scalar="double")


@pytest.fixture(scope="session")
def stream(gains):
    """The paper's four trips with swing control, recorded from the twin on the plant."""
    from crane_servo.experiments.parity import record_stream

    return record_stream(gains, backend="python")


@contextlib.contextmanager
def _default_dispositions() -> Iterator[None]:
    """Children started inside get the default action of the stop signals (SIGINT, SIGTERM,
    SIGHUP, SIGQUIT), as from a terminal: a shell without job control starts background jobs
    with SIGINT ignored, ``nohup`` ignores SIGHUP, and an ignored signal stays ignored across
    exec (rightly: the run then does not stop on it). A handler here becomes the default
    action in a child."""
    names = ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT")
    handler = {s: (signal.default_int_handler if s == "SIGINT" else lambda n, f: None)
               for s in names}
    previous = {s: signal.signal(getattr(signal, s), handler[s]) for s in names}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(getattr(signal, s), old)


@pytest.fixture
def default_dispositions() -> Callable[[], ContextManager[None]]:
    """``with default_dispositions(): Popen(...)`` starts a child whose stop signals have their
    default action, however the test run itself was started."""
    return _default_dispositions
