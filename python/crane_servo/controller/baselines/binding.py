"""The C++ baselines (``crane_servo_baselines.h``) through cffi: shaper, shaped profile,
LQR travel law, PID axis. The same library as :mod:`crane_servo.controller.binding`; the
declarations come from the header's cffi section."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import cffi
import numpy as np

from ...errors import ConfigError, CraneServoError
from ..binding import library_path
from .shaping import Shaper

__all__ = ["header_path", "load", "library_shaper", "library_shaped_profile", "LibraryLqrTravel",
           "LibraryPidAxis"]

_PACKAGE_LIB = Path(__file__).resolve().parents[2] / "_lib"
_STATUS = {1: "CS_ERR_NULL", 2: "CS_ERR_STORAGE", 3: "CS_ERR_CONFIG"}


def header_path() -> Path:
    """Return ``crane_servo_baselines.h``: the packaged copy, or the source tree's."""
    for path in (_PACKAGE_LIB / "include" / "crane_servo" / "crane_servo_baselines.h",
                 Path(__file__).resolve().parents[4] / "include" / "crane_servo" /
                 "crane_servo_baselines.h"):
        if path.is_file():
            return path
    raise CraneServoError("crane_servo_baselines.h was not found next to the package")


@lru_cache(maxsize=None)
def load() -> tuple[cffi.FFI, Any]:
    """Return ``(ffi, lib)`` for the baselines' C ABI, loading it once.

    Raises
    ------
    CraneServoError
        If the header or the library is missing, or the library has no baselines.
    """
    text = header_path().read_text()
    try:
        body = text.split("/* cffi:begin */", 1)[1].split("/* cffi:end */", 1)[0]
    except IndexError as exc:
        raise CraneServoError("crane_servo_baselines.h has no cffi section") from exc
    ffi = cffi.FFI()
    ffi.cdef(body.replace("CS_API ", ""))
    path = library_path()
    try:
        lib = ffi.dlopen(str(path))
        lib.cs_bl_storage_align  # a library built before the baselines has no cs_bl_*
    except (OSError, AttributeError) as exc:
        raise CraneServoError(f"{path} has no baseline controllers (cs_bl_*): "
                              f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                              ) from None
    return ffi, lib


def _check(status: int, what: str) -> None:
    if status != 0:
        raise ConfigError(f"{what} refused by the library ({_STATUS.get(status, status)})")


def _storage(ffi: cffi.FFI, lib: Any, size: int) -> tuple[Any, Any]:
    align = int(lib.cs_bl_storage_align())
    raw = ffi.new("char[]", size + align)
    addr = int(ffi.cast("uintptr_t", raw))
    return raw, raw + ((-addr) % align)


def library_shaper(kind: str, rope: float, gravity: float, ts: float) -> Shaper:
    """The C++ :func:`~crane_servo.controller.baselines.shaping.design_shaper`."""
    ffi, lib = load()
    out = ffi.new("cs_bl_shaper_d *")
    _check(lib.cs_bl_shaper_design_d({"zv": 0, "zvd": 1}[kind], rope, gravity, ts, out),
           "shaper")
    return Shaper(tuple(int(out.delay[i]) for i in range(out.count)),
                  tuple(float(out.weight[i]) for i in range(out.count)))


def library_shaped_profile(kind: str, distance: float, hoist: Any, *, accel_max: float,
                           speed_max: float, gravity: float, ts: float, n_final: int,
                           follow_rope: bool) -> np.ndarray:
    """The C++ shaped travel acceleration of a move (``n_final`` samples).

    ``hoist`` is a :class:`~crane_servo.controller.baselines.reference.HoistSchedule`.
    """
    ffi, lib = load()
    settings = ffi.new("cs_bl_profile_settings_d *", {
        "kind": {"zv": 0, "zvd": 1}[kind], "follow_rope": int(follow_rope),
        "accel_max": accel_max, "speed_max": speed_max, "gravity": gravity, "ts": ts,
        "n_final": n_final})
    h = ffi.new("cs_bl_hoist_d *", {"l0": hoist.l0, "n_blend": hoist.plan.n_blend,
                                     "n_cruise": hoist.plan.n_cruise,
                                     "accel": hoist.plan.accel, "start": hoist.start})
    raw, storage = _storage(ffi, lib, int(lib.cs_bl_profile_size_d()))
    handle = ffi.new("cs_bl_profile_d **")
    _check(lib.cs_bl_profile_plan_d(storage, lib.cs_bl_profile_size_d(), settings, distance,
                                    h, handle), "shaped profile")
    out = np.zeros(n_final)
    _check(lib.cs_bl_profile_next_d(handle[0], n_final, ffi.cast("double *", out.ctypes.data)),
           "shaped profile")
    del raw
    return out


class LibraryLqrTravel:
    """The C++ LQR travel law (``lqr_travel.hpp``) for a design table.

    Parameters
    ----------
    design : LqrDesign
        The gain table (at most 16 lengths).
    phi, gamma, lam, alpha1, alpha2, u_max, ts : float
        The travel axis's feedforward, friction, limit and sample time.
    """

    def __init__(self, design: Any, *, phi: float, gamma: float, lam: float, alpha1: float,
                 alpha2: float, u_max: float, ts: float) -> None:
        ffi, lib = load()
        n = len(design.lengths)
        if n > 16:
            raise ConfigError(f"the library's LQR table holds 16 lengths, not {n}")
        table = ffi.new("cs_bl_lqr_table_d *")
        table.count = n
        for i in range(n):
            table.length[i] = float(design.lengths[i])
            for j, v in enumerate(np.asarray(design.A[i]).ravel()):
                table.a[i][j] = float(v)
            for j in range(4):
                table.b[i][j] = float(design.B[i][j])
                table.k[i][j] = float(design.K[i][j])
            for j, v in enumerate(np.asarray(design.L[i]).ravel()):
                table.l[i][j] = float(v)
        travel = ffi.new("cs_bl_travel_d *", {"phi": phi, "gamma": gamma, "lambda": lam,
                                               "alpha1": alpha1, "alpha2": alpha2,
                                               "u_max": u_max, "ts": ts})
        self._ffi, self._lib = ffi, lib
        self._raw, storage = _storage(ffi, lib, int(lib.cs_bl_lqr_size_d()))
        handle = ffi.new("cs_bl_lqr_d **")
        _check(lib.cs_bl_lqr_init_d(storage, lib.cs_bl_lqr_size_d(), table, travel, handle),
               "LQR table")
        self._handle = handle[0]
        self._out = ffi.new("cs_bl_lqr_out_d *")
        self._estimate = ffi.new("double[4]")

    def reset(self, x0: float) -> None:
        """Estimate ``[x0, 0, 0, 0]``."""
        _check(self._lib.cs_bl_lqr_reset_d(self._handle, x0), "LQR reset")

    def step(self, x_r: float, v_r: float, a_r: float, y_x: float, y_l: float,
             y_theta: float) -> tuple[float, float, float, float, float]:
        """``(u_ff, u_fb, u_raw, u, friction)`` of one step (the estimate advances)."""
        _check(self._lib.cs_bl_lqr_step_d(self._handle, x_r, v_r, a_r, y_x, y_l, y_theta,
                                          self._out, self._estimate), "LQR step")
        o = self._out
        return o.u_ff, o.u_fb, o.u_raw, o.u, o.friction

    @property
    def estimate(self) -> np.ndarray:
        """``[x_hat, v_hat, theta_hat, omega_hat]`` the next step uses."""
        return np.array([self._estimate[i] for i in range(4)])


class LibraryPidAxis:
    """The C++ PID axis (``pid_axis.hpp``) with gains of
    :func:`~crane_servo.controller.baselines.pid.design_pid_axis`."""

    def __init__(self, gains: Any, ts: float) -> None:
        ffi, lib = load()
        g = ffi.new("cs_bl_pid_gains_d *", {"kp_x": gains.kp_x, "kp_v": gains.kp_v,
                                             "ki_ts": gains.kp_v * ts / gains.ti,
                                             "alpha": gains.alpha, "u_max": gains.u_max,
                                             "ts": ts})
        self._ffi, self._lib = ffi, lib
        self._raw, storage = _storage(ffi, lib, int(lib.cs_bl_pid_size_d()))
        handle = ffi.new("cs_bl_pid_d **")
        _check(lib.cs_bl_pid_init_d(storage, lib.cs_bl_pid_size_d(), g, handle), "PID gains")
        self._handle = handle[0]
        self._u = ffi.new("double[3]")
        self.v_f = 0.0

    def reset(self, p0: float, integral: float = 0.0) -> None:
        """At rest, the integral preset to ``integral`` [V] (``p0`` is not needed: the
        first step has no speed)."""
        del p0
        _check(self._lib.cs_bl_pid_reset_d(self._handle, integral), "PID reset")
        self.v_f = 0.0

    def step(self, p_r: float, v_r: float, y: float) -> tuple[float, float]:
        """``(u_raw, u)`` of one step."""
        u = self._u
        _check(self._lib.cs_bl_pid_step_d(self._handle, p_r, v_r, y, u, u + 1, u + 2),
               "PID step")
        self.v_f = float(u[2])
        return float(u[0]), float(u[1])
