"""Processor-in-the-loop (PIL): each firmware image against the host library, same stream.

The stream is the paper's experiment: the four trips of :func:`crane_servo.model.trips.paper_trips`
recorded closed-loop on the simulated crane (:func:`crane_servo.experiments.parity.record_stream`,
5600 samples), rounded to IEEE single precision (the wire format is float32) and replayed
open-loop, so the host and every image see the very same numbers. Float images are compared
with the host float library, fixed-point images with the host fixed-point library and the
host double library.

Typical use::

    from crane_servo.design.gains import design
    from crane_servo.target import image_gains, pil
    built = {n: image_gains.image_for(n, design(), pil.default_config())
             for n in ("an386-float", "an385-fixed")}
    stream = pil.paper_stream()
    result = pil.compare_image(built["an386-float"], stream)
    result.max_du_vs_host, result.insn_per_step

Command line: ``crane-servo pil`` (and ``crane-servo budget``, :mod:`crane_servo.target.budget`).
The parts: :mod:`~crane_servo.target.images` (what is built and how),
:mod:`~crane_servo.target.replay_format` (the files), :mod:`~crane_servo.target.qemu`
(running an image), :mod:`~crane_servo.target.budget` (instructions, flash, RAM).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..types.config import ControllerConfig
from ..design.fixed_formats import FIXED_VS_DOUBLE_BOUND_V
from ..errors import CraneServoError
from .images import Image
from .qemu import FirmwareRun, run_image

if TYPE_CHECKING:
    from ..design.gains import Gains
    from ..experiments.parity import MeasurementStream

__all__ = ["FIXED_VS_HOST_FIXED_TOLERANCE_V", "FLOAT_TOLERANCE_V", "PilResult",
           "compare_image", "default_config", "float32_stream", "format_pil", "host_voltages",
           "paper_stream", "truncate_stream"]

#: Largest |du| allowed between a float image and the host float library [V]: none. The
#: images compute the same IEEE single-precision operations in the same order (no FMA
#: contraction, -ffp-contract=off everywhere) with the same newlib-equivalent rounding of
#: sin/cos/sqrt on the values the paper run reaches, and are measured bit-identical.
FLOAT_TOLERANCE_V = 0.0
#: Largest |du| between a fixed-point image and the host fixed-point library [V]: none. Both
#: run the same integer arithmetic on the same float32 stream and convert the result once.
FIXED_VS_HOST_FIXED_TOLERANCE_V = 0.0


def default_config() -> ControllerConfig:
    """The paper's firmware configuration: the paper's design with the paper's t_p correction
    (the firmware replays the paper's experiment; a designed configuration defaults to the
    smooth correction).

    ``firmware_sim/config/`` holds it as designed on one machine (header and ``gains.json``);
    designed on another, its last bits may differ (the DARE's rounding depends on the BLAS
    kernel), so an image is compared with its own ``gains.json``
    (:func:`~crane_servo.target.image_gains.image_config`), never with this.
    """
    from ..types.config import CorrectionMode
    from ..design.gains import design
    return design().config.replace(correction=CorrectionMode.PAPER)


def paper_stream(gains: Gains | None = None) -> MeasurementStream:
    """Record the paper's experiment (4 trips, 5600 samples) and round it to float32.

    Parameters
    ----------
    gains : crane_servo.design.gains.Gains, optional
        The design (default: :func:`crane_servo.design.gains.design`).

    Returns
    -------
    crane_servo.experiments.parity.MeasurementStream
        The closed-loop stream of the library controller on the simulated crane, as the
        firmware receives it (:func:`float32_stream`).
    """
    from ..design.gains import design
    from ..experiments.parity import record_stream
    return float32_stream(record_stream(gains or design(), backend="library"))


def float32_stream(stream: MeasurementStream) -> MeasurementStream:
    """Return ``stream`` with its measurements, reset state and targets rounded to float32.

    The replay format carries float32; rounding here makes the host see what the firmware
    sees (a fixed-point image converts the float32 value, not the double it came from).
    """
    f = lambda v: float(np.float32(v))
    trips = tuple(dataclasses.replace(t, x_target=f(t.x_target), l_target=f(t.l_target))
                  for t in stream.trips)
    return dataclasses.replace(stream, y=np.asarray(stream.y, np.float32).astype(np.float64),
                               x0=f(stream.x0), l0=f(stream.l0), trips=trips)


def truncate_stream(stream: MeasurementStream, n_samples: int | None) -> MeasurementStream:
    """Return the first ``n_samples`` samples of ``stream`` (all of it for None), with the
    trips that start within them (the trips of a recorded stream are back to back)."""
    n = stream.y.shape[0]
    if n_samples is None or n_samples >= n:
        return stream
    if n_samples < 1:
        raise CraneServoError("a stream needs at least one sample")
    n_trip = n // max(len(stream.trips), 1)
    trips = stream.trips[:-(-n_samples // n_trip)] if n_trip else stream.trips
    return dataclasses.replace(stream, y=stream.y[:n_samples], u=stream.u[:n_samples],
                               trips=tuple(trips))



def host_voltages(config: ControllerConfig, stream: MeasurementStream, scalar: str) -> np.ndarray:
    """The host library's voltages on ``stream`` (:func:`crane_servo.experiments.parity.replay`)."""
    from ..experiments.parity import replay
    return replay(config, stream, "library", scalar)



@dataclass(frozen=True)
class PilResult:
    """One image on one stream against the host library.

    Attributes
    ----------
    image : str
        Image name.
    scalar : str
        Its scalar.
    samples : int
        Samples replayed.
    max_du_vs_host : float
        max |du| [V] against the host library of the same scalar.
    max_du_vs_double : float
        max |du| [V] against the host library in double.
    tolerance_host : float
        The bound ``max_du_vs_host`` is held to.
    tolerance_double : float or None
        The bound ``max_du_vs_double`` is held to (None: not checked, float images).
    first_fault : int or None
        First faulted sample.
    exit_status : int
        Firmware exit status.
    insn_per_step, max_block_insn_per_step : float
        Instruction budget (NaN without icount / on the host).
    """

    image: str
    scalar: str
    samples: int
    max_du_vs_host: float
    max_du_vs_double: float
    tolerance_host: float
    tolerance_double: float | None
    first_fault: int | None
    exit_status: int
    insn_per_step: float
    max_block_insn_per_step: float

    @property
    def passed(self) -> bool:
        """Whether the image ran cleanly and met every bound it is held to."""
        ok = (self.exit_status == 0 and self.first_fault is None
              and self.max_du_vs_host <= self.tolerance_host)
        if self.tolerance_double is not None:
            ok = ok and self.max_du_vs_double <= self.tolerance_double
        return ok


def compare_image(image: Image, stream: MeasurementStream, config: ControllerConfig | None = None,
                  icount: bool = True, references: dict[str, np.ndarray] | None = None,
                  run: FirmwareRun | None = None) -> PilResult:
    """Replay ``stream`` through ``image`` and compare with the host library.

    Float images are held to :data:`FLOAT_TOLERANCE_V` against the host float library;
    fixed-point images to :data:`FIXED_VS_HOST_FIXED_TOLERANCE_V` against the host fixed
    library and to ``fixed_formats.FIXED_VS_DOUBLE_BOUND_V`` against the host double library.

    Parameters
    ----------
    image : Image
        A built image.
    stream : MeasurementStream
        Already float32 (:func:`float32_stream`).
    config : ControllerConfig, optional
        The configuration the image was built with (default: its ``gains.json``,
        :func:`~crane_servo.target.image_gains.image_config`).
    icount : bool
        Run QEMU with ``-icount shift=0`` (instruction budget).
    references : dict, optional
        Cache of host voltages per scalar, filled as needed.
    run : FirmwareRun, optional
        An existing run of this image on this stream (not run again).
    """
    from .image_gains import image_config

    config = config or image_config(image)
    refs = references if references is not None else {}

    def ref(scalar: str) -> np.ndarray:
        if scalar not in refs:
            refs[scalar] = host_voltages(config, stream, scalar)
        return refs[scalar]

    run = run or run_image(image, stream, icount=icount)
    n = min(run.u.shape[0], stream.y.shape[0])
    u = run.u[:n]
    du_double = float(np.max(np.abs(u - ref("double")[:n])))
    scalar = image.spec.scalar
    du_host = float(np.max(np.abs(u - ref(scalar)[:n].astype(np.float32))))
    tol_host = FIXED_VS_HOST_FIXED_TOLERANCE_V if scalar == "fixed" else FLOAT_TOLERANCE_V
    tol_double = FIXED_VS_DOUBLE_BOUND_V if scalar == "fixed" else None
    return PilResult(image.spec.name, scalar, n, du_host, du_double, tol_host, tol_double,
                     run.first_fault, run.exit_status, run.insn_per_step,
                     run.max_block_insn_per_step)


def format_pil(results: Sequence[PilResult]) -> list[str]:
    """Return the PIL comparison as text lines."""
    lines = [f"{'image':<15} {'scalar':<6} {'samples':>7} {'vs host same scalar':>22} "
             f"{'vs host double':>26}  result"]
    for r in results:
        host = f"{r.max_du_vs_host:.3e} V <= {r.tolerance_host:.0e}"
        dbl = f"{r.max_du_vs_double:.3e} V"
        if r.tolerance_double is not None:
            dbl += f" <= {r.tolerance_double:g}"
        fault = "" if r.first_fault is None else f" fault@{r.first_fault}"
        lines.append(f"{r.image:<15} {r.scalar:<6} {r.samples:>7} {host:>22} {dbl:>26}  "
                     f"{'pass' if r.passed else 'FAIL'}{fault}")
    return lines
