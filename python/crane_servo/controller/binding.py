"""The C library through cffi in ABI mode.

The declarations come from ``crane_servo.h`` itself (the part between its ``cffi:begin`` and
``cffi:end`` markers), so struct layouts are the header's, not hand-written mirrors. The
library is looked up in ``$CRANE_SERVO_LIBRARY``, then in the package's ``_lib`` folder
(where ``pip install .`` puts it).

:class:`LibraryController` has the interface of
:class:`crane_servo.controller.twin.servo_controller.TwinController`, so the two are
interchangeable.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import cffi
import numpy as np

from ..types.config import AxisConfig, ControllerConfig, HoistZone, Status
from ..errors import ConfigError, CraneServoError, LibraryError
from ..validation import PLAIN_FLOATS, integer, real

__all__ = ["LibraryController", "Scalar", "library_path", "header_path", "load", "version",
           "fixed_saturations", "reset_fixed_saturations"]

Scalar = Literal["double", "float", "fixed"]
_SUFFIX = {"double": "d", "float": "f", "fixed": "q"}
# The C types of each scalar's interface: the fixed-point controller (_q) takes and returns
# double (it converts at the edge) and is configured from cs_config_d.
_IO_SUFFIX = {"double": "d", "float": "f", "fixed": "d"}
_PACKAGE_LIB = Path(__file__).resolve().parents[1] / "_lib"


def library_path() -> Path:
    """Return the shared library in use (``$CRANE_SERVO_LIBRARY`` or the packaged one).

    Raises
    ------
    CraneServoError
        If no library is found.
    """
    env = os.environ.get("CRANE_SERVO_LIBRARY")
    candidates = [Path(env)] if env else sorted(_PACKAGE_LIB.glob("*crane_servo*.so*")) + \
        sorted(_PACKAGE_LIB.glob("*crane_servo*.dylib")) + \
        sorted(_PACKAGE_LIB.glob("*crane_servo*.dll"))
    for path in candidates:
        if path.is_file():
            return path
    if env:
        raise CraneServoError(f"CRANE_SERVO_LIBRARY={env} is not a file")
    raise CraneServoError(
        "the crane_servo shared library was not found: install the package with "
        "`pip install .` or set CRANE_SERVO_LIBRARY to libcrane_servo.so")


def header_path() -> Path:
    """Return ``crane_servo.h``: the packaged copy, or the one in the source tree."""
    for path in (_PACKAGE_LIB / "include" / "crane_servo" / "crane_servo.h",
                 Path(__file__).resolve().parents[3] / "include" / "crane_servo" /
                 "crane_servo.h"):
        if path.is_file():
            return path
    raise CraneServoError("crane_servo.h was not found next to the package")


def _declarations(text: str) -> str:
    try:
        body = text.split("/* cffi:begin */", 1)[1].split("/* cffi:end */", 1)[0]
    except IndexError as exc:
        raise CraneServoError("crane_servo.h has no cffi:begin/cffi:end section") from exc
    return body.replace("CS_API ", "")


@lru_cache(maxsize=None)
def load() -> tuple[cffi.FFI, Any]:
    """Return ``(ffi, lib)`` for the library, loading it once."""
    ffi = cffi.FFI()
    ffi.cdef(_declarations(header_path().read_text()))
    path = library_path()
    try:
        lib = ffi.dlopen(str(path))
        lib.cs_version  # a shared library that is not ours has no cs_* symbols
    except (OSError, AttributeError) as exc:
        raise CraneServoError(f"{path} is not the crane_servo shared library: "
                              f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                              ) from None
    return ffi, lib


def version() -> str:
    """Return the library's version string."""
    ffi, lib = load()
    return ffi.string(lib.cs_version()).decode()


def fixed_saturations() -> int:
    """Return the fixed-point saturation events since the last reset (process-wide)."""
    _, lib = load()
    return int(lib.cs_fixed_saturations())


def reset_fixed_saturations() -> None:
    """Clear the fixed-point saturation-event counter."""
    _, lib = load()
    lib.cs_fixed_saturations_reset()


_SIGNAL_VECTORS = {
    "y": ("y_x", "y_l", "y_theta"),
    "a_r": ("a_xr", "a_lr"),
    "u_c": ("u_cx", "u_cl"),
    "x_rm": ("x_rm", "v_xrm", "l_rm", "v_lrm"),
    "x_hat": ("xhat_x", "xhat_vx", "xhat_l", "xhat_vl"),
    "fd_hat": ("fd_hat_x", "fd_hat_l"),
    "u_ff": ("u_ff_x", "u_ff_l"),
    "u_fb": ("u_fb_x", "u_fb_l"),
    "u_raw": ("u_raw_x", "u_raw_l"),
    "u": ("u_x", "u_l"),
}


class LibraryController:
    """The C++ controller, in ``double``, ``float`` or fixed point, behind the C ABI.

    Parameters
    ----------
    config : ControllerConfig
        Configuration to validate and run.
    scalar : {"double", "float", "fixed"}
        Which build of the controller to use. ``"fixed"`` is the per-quantity fixed-point
        controller (``cs_*_q``, formats of ``fixed_formats_paper.hpp``) with double I/O.

    Raises
    ------
    LibraryError
        If the library refuses the configuration (``CS_ERR_CONFIG``) or the storage.
    """

    def __init__(self, config: ControllerConfig, scalar: Scalar = "double") -> None:
        if not isinstance(scalar, str) or scalar not in _SUFFIX:
            raise ConfigError(
                f"scalar must be 'double', 'float' or 'fixed', not {scalar!r:.60}")
        if not isinstance(config, ControllerConfig):
            raise ConfigError(f"config must be a ControllerConfig, got {type(config).__name__}")
        self._ffi, self._lib = load()
        self.config = config
        self.scalar = scalar
        sfx = _SUFFIX[scalar]
        self._fn = {name: getattr(self._lib, f"cs_{name}_{sfx}")
                    for name in ("init", "reset", "start_move", "step", "signals_get",
                                 "step_many", "storage_size")}
        io = _IO_SUFFIX[scalar]
        self._ctype = "double" if io == "d" else "float"
        size = int(self._fn["storage_size"]())
        align = int(self._lib.cs_storage_align())
        # Over-allocate and align by hand: cffi's new() only promises malloc alignment.
        self._raw = self._ffi.new("char[]", size + align)
        addr = int(self._ffi.cast("uintptr_t", self._raw))
        self._storage = self._raw + ((-addr) % align)
        self._c_config = self._ffi.new(f"cs_config_{io} *")
        _fill_config(self._c_config, config)
        handle = self._ffi.new(f"cs_controller_{sfx} **")
        self._check(self._fn["init"](self._storage, size, self._c_config, handle))
        self._handle = handle[0]
        self._step = self._fn["step"]
        self._u = self._ffi.new(f"{self._ctype}[2]")
        self._signals = self._ffi.new(f"cs_signals_{io} *")
        self.last_status = Status.OK

    def _check(self, status: int) -> int:
        if status not in (Status.OK, Status.FAULT):
            raise LibraryError(int(status), self._ffi.string(
                self._lib.cs_status_name(status)).decode(),
                self._ffi.string(self._lib.cs_last_error()).decode())
        return int(status)

    @property
    def faulted(self) -> bool:
        """Whether the last step returned a fault (the controller is in its safe state)."""
        return self.last_status == Status.FAULT

    def reset(self, x0: float, l0: float) -> None:
        """Reset states to ``[x0, 0, l0, 0]`` and clear faults."""
        self._check(self._fn["reset"](self._handle, real("reset: x0", x0),
                                      real("reset: l0", l0)))
        self.last_status = Status.OK

    def start_move(self, x_target: float, l_target: float,
                   zone: HoistZone = HoistZone.ACCELERATING) -> None:
        """Start a trip to ``(x_target, l_target)``.

        Raises
        ------
        LibraryError
            ``CS_ERR_BUSY`` while a move runs, ``CS_ERR_MOVE`` for a refused target.
        """
        # Any int32 zone goes to the library, which refuses an unknown one (CS_ERR_MOVE).
        zone = integer("start_move: zone", zone, low=-2 ** 31, high=2 ** 31 - 1)
        self._check(self._fn["start_move"](self._handle, real("start_move: x_target", x_target),
                                           real("start_move: l_target", l_target), zone))

    def step(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, dict[str, Any]]:
        """Run one control step.

        Parameters
        ----------
        y_x, y_l, y_theta : float
            Measured trolley position [m], rope length [m], swing angle [rad].

        Returns
        -------
        u : numpy.ndarray
            Applied voltages ``[u_x, u_l]`` (zero on a fault).
        signals : dict
            Every signal of the step: the keys of
            :data:`crane_servo.controller.twin.servo_controller.SIGNAL_NAMES`.
        """
        u, _ = self.step_voltages(y_x, y_l, y_theta)
        return u, self.signals()

    def step_voltages(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, Status]:
        """Run one control step and return only ``(u, status)``: :meth:`step` without reading
        the signals back (one C call instead of two), for loops that do not record them.

        Parameters
        ----------
        y_x, y_l, y_theta : float
            Measured trolley position [m], rope length [m], swing angle [rad].

        Returns
        -------
        u : numpy.ndarray
            Applied voltages ``[u_x, u_l]`` (zero on a fault).
        status : Status
            ``Status.OK`` or ``Status.FAULT``.
        """
        if not (type(y_x) in PLAIN_FLOATS and type(y_l) in PLAIN_FLOATS
                and type(y_theta) in PLAIN_FLOATS):
            # cffi would take a bool as 1.0 and raise TypeError / OverflowError on the rest.
            y_x, y_l, y_theta = real("y_x", y_x), real("y_l", y_l), real("y_theta", y_theta)
        status = self._check(self._step(self._handle, y_x, y_l, y_theta, self._u))
        self.last_status = Status.OK if status == Status.OK else Status(status)
        return np.array([self._u[0], self._u[1]]), self.last_status

    def signals(self) -> dict[str, Any]:
        """Return the signals of the last step."""
        self._check(self._fn["signals_get"](self._handle, self._signals))
        s = self._signals
        out: dict[str, Any] = {"sample": int(s.sample), "phase": int(s.phase),
                               "faults": int(s.faults), "flags": int(s.flags)}
        for field_name, keys in _SIGNAL_VECTORS.items():
            values = getattr(s, field_name)
            for i, key in enumerate(keys):
                out[key] = float(values[i])
        out["dtheta"] = float(s.dtheta)
        return out

    def step_many(self, y: np.ndarray) -> np.ndarray:
        """Run one step per row of ``y`` (n x 3) and return the voltages (n x 2).

        Stops at the first fault; the rows after it stay zero.
        """
        dtype = np.float64 if self._ctype == "double" else np.float32
        try:
            given = np.asarray(y)
        except (ValueError, TypeError) as exc:  # ragged nested sequences
            raise ConfigError(f"y must be an n x 3 array of numbers: {exc}") from None
        if given.dtype.kind not in "iuf":
            raise ConfigError(f"y must be an n x 3 array of numbers, got dtype {given.dtype}")
        if given.ndim not in (1, 2) or given.shape[-1] != 3:
            raise ConfigError(f"y must be n x 3 (x, l, theta) or 3 numbers, got shape "
                              f"{given.shape}")
        with np.errstate(over="ignore"):  # a float32 overflow is inf: a measurement fault
            y = np.ascontiguousarray(np.array(given, dtype=dtype, ndmin=2))
        u = np.zeros((y.shape[0], 2), dtype=dtype)
        done = self._ffi.new("size_t *")
        self.last_status = Status(self._check(self._fn["step_many"](
            self._handle, self._ffi.cast(f"{self._ctype} *", self._ffi.from_buffer(y)),
            y.shape[0], self._ffi.cast(f"{self._ctype} *", self._ffi.from_buffer(u)), done)))
        return u.astype(np.float64)


def _fill_config(c_config: Any, config: ControllerConfig) -> None:
    """Copy a ControllerConfig into a ``cs_config_*`` struct, field by field."""
    def put(target: Any, name: str, value: Any, label: str) -> None:
        try:
            setattr(target, name, int(value) if isinstance(value, (bool, int, np.integer))
                    else float(value))
        except (TypeError, ValueError, OverflowError) as exc:
            raise ConfigError(f"{label} does not fit the C configuration: {exc}") from None

    for name, value in config.to_dict().items():
        if isinstance(value, dict):
            continue
        put(c_config, name, value, name)
    for axis_name in ("travel", "hoist"):
        axis: AxisConfig = getattr(config, axis_name)
        c_axis = getattr(c_config, axis_name)
        for name, value in axis.__dict__.items():
            put(c_axis, name, value, f"{axis_name}.{name}")
    for name, value in config.enhanced.__dict__.items():
        put(c_config.enhanced, name, value, f"enhanced.{name}")
