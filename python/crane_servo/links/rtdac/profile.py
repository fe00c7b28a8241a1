"""The crane profile: how a crane is wired to its RT-DAC/USB2 board.

Everything ``docs/guides/rtdac.md`` marks as an *assumption* lives here, in a TOML (or JSON)
file read with :func:`load_profile` and checked field by field (errors read ``FILE: FIELD:
RULE``): the USB IDs and endpoints, which encoder channel is which axis and its metres (or
radians) per count and sign, which PWM channel drives which motor with what prescaler, how the
sign of a voltage is encoded (a direction bit on a digital output, or an offset code with
width 2048 = 0 V), the volts of a full-scale width, the limit-switch bits, and the loop's
late-sample rule. The committed default is the INTECO crane in the paper's 2-D use
(``profiles/inteco_2d.toml``, :func:`default_profile_path`); the format is documented in
``docs/guides/rtdac.md``.

Conversions (one place for the PC loop and the simulated board):

- voltage -> PWM (:meth:`Motor.encode`): clip to the full scale, ``n = round(|u| / q)``
  (half to even, as :class:`~crane_servo.sim.plant.CranePlant` rounds with ``pwm_step = q``)
  with the step ``q = volts_full_scale / steps``, so a plant with ``pwm_step = q`` applies
  exactly what the board does;
- counts -> position (:meth:`EncoderAxis.position`): ``y = (sign * delta + round(home /
  per_count)) * per_count``, ``delta`` the counter's signed change since the reset: the home
  position is put on the encoder grid, so a reading is a whole number of counts, as the
  simulation's encoders give.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Literal

from ...errors import ConfigError
from ...files.document import Document, read_document
from ...files.limits import ROPE_MAX_M, UINT32_MAX, VOLTAGE_MAX_V
from .codec import N_ENCODERS, N_PWM, WriteCommand

__all__ = ["EncoderAxis", "Motor", "Switch", "UsbSettings", "Profile", "load_profile",
           "default_profile_path", "default_profile", "AXES", "MOTORS"]

#: Measured axes, in the controller's order ``[y_x, y_l, y_theta]``.
AXES = ("x", "l", "theta")
#: Driven axes, in the order of ``[u_x, u_l]``.
MOTORS = ("x", "l")
_DIO_BITS = 26  # writable digital I/O bits (bits 0-14 even word, 15-25 odd word)


@dataclass(frozen=True)
class EncoderAxis:
    """One measured axis: its encoder channel, scale and sign.

    Attributes
    ----------
    channel : int
        Encoder 0-7 of the board.
    per_count : float
        Metres (x, l) or radians (theta) per count, > 0.
    sign : int
        +1 when the counter counts up as the axis moves positive, else -1.
    """

    channel: int
    per_count: float
    sign: int

    def home_counts(self, home: float) -> int:
        """The home position as a whole number of counts: ``round(home / per_count)``."""
        return round(home / self.per_count)

    def position(self, delta: int, home: float) -> float:
        """The axis position of a counter change ``delta`` since the reset at ``home``."""
        return float((self.sign * delta + self.home_counts(home)) * self.per_count)


@dataclass(frozen=True)
class Motor:
    """One drive: PWM channel, prescaler, resolution and the sign encoding.

    Attributes
    ----------
    pwm_channel : int
        PWM 0-7.
    prescaler : int
        PWM prescaler (16 bits).
    pwm_bits : int
        8 or 12 (the mode bit written).
    sign_encoding : {"direction_bit", "offset"}
        ``direction_bit``: width = |u|, sign on a digital output bit; ``offset``: width =
        ``offset_zero + u`` in steps (``offset_zero`` = 0 V).
    direction_bit : int or None
        Digital output bit of the direction (``direction_bit`` encoding).
    positive_level : bool
        Level of ``direction_bit`` for a positive voltage.
    offset_zero : int
        Width of 0 V (``offset`` encoding).
    volts_full_scale : float
        Volts of the full-scale width (``2^bits - 1``, or ``2^bits - 1 - offset_zero``).
    polarity : int
        +1, or -1 when the motor is wired so that a positive voltage moves the axis negative.
    stop_width : int
        The width written when the run stops (0; with the offset encoding, where width 0 is
        full reverse, ``offset_zero`` unless the profile says otherwise).
    """

    pwm_channel: int
    prescaler: int
    pwm_bits: int
    sign_encoding: Literal["direction_bit", "offset"]
    direction_bit: int | None
    positive_level: bool
    offset_zero: int
    volts_full_scale: float
    polarity: int
    stop_width: int = 0

    @cached_property
    def max_width(self) -> int:
        """Largest width of the channel's mode: ``2^bits - 1``."""
        return (1 << self.pwm_bits) - 1

    @cached_property
    def steps(self) -> int:
        """Width steps from 0 V to full scale."""
        if self.sign_encoding == "offset":
            return self.max_width - self.offset_zero
        return self.max_width

    @cached_property
    def step(self) -> float:
        """Volts per width step, ``q = volts_full_scale / steps`` [V]."""
        return self.volts_full_scale / self.steps

    def encode(self, u: float) -> tuple[int, bool]:
        """Width and direction level of the controller voltage ``u`` [V] (clipped)."""
        v = self.polarity * u
        if not math.isfinite(v):
            raise ConfigError(f"motor voltage must be finite, got {u!r}")
        top = self.volts_full_scale
        v = min(max(v, -top), top)
        if self.sign_encoding == "offset":
            n = min(max(round(v / self.step), -self.steps), self.steps)
            return self.offset_zero + n, self.positive_level
        n = min(round(abs(v) / self.step), self.steps)
        return n, (v >= 0) == self.positive_level

    def decode(self, width: int, level: bool) -> float:
        """The voltage [V] at the motor's axis of a width and a direction level."""
        if self.sign_encoding == "offset":
            return self.polarity * ((width - self.offset_zero) * self.step)
        volts = width * self.step
        return self.polarity * (volts if level == self.positive_level else -volts)



@dataclass(frozen=True)
class Switch:
    """A digital input that stops the run when active (limit switch, thermal flag).

    Attributes
    ----------
    name : str
        What it is (``x_min``, ``thermal_x``...), for the report.
    bit : int
        Digital input bit 0-31.
    active_high : bool
        Active when the bit reads 1 (else when it reads 0).
    """

    name: str
    bit: int
    active_high: bool

    def active(self, inputs: int) -> bool:
        """True when the switch is active in the 32-bit input word."""
        return bool((inputs >> self.bit) & 1) == self.active_high


@dataclass(frozen=True)
class UsbSettings:
    """How the board is found and reached on USB.

    Attributes
    ----------
    vendor_id, product_id : int
        USB IDs (*assumption*; ``crane-servo rtdac --list`` shows the candidates).
    out_endpoint, in_endpoint : int
        Bulk endpoint addresses (0x02 and 0x84 on the FX2 logic).
    interface : int
        Interface number claimed.
    timeout_ms : int
        Timeout of one bulk transfer [ms].
    """

    vendor_id: int
    product_id: int
    out_endpoint: int
    in_endpoint: int
    interface: int
    timeout_ms: int


@dataclass(frozen=True)
class Profile:
    """A crane on an RT-DAC/USB2 board (see the module docstring).

    Attributes
    ----------
    name : str
        What the profile describes.
    source : str
        The file it was read from.
    usb : UsbSettings
        USB IDs, endpoints, timeout.
    logic_version : int or None
        The logic version the board must report (None: not checked).
    application : str or None
        The application name the board must report (None: not checked).
    encoders : dict of str to EncoderAxis
        ``x``, ``l``, ``theta``.
    motors : dict of str to Motor
        ``x``, ``l``.
    switches : tuple of Switch
        Inputs that stop the run.
    pin_mode, pin_direction : int
        Digital I/O pin mode and direction words written every sample.
    max_late_in_row : int
        Late samples in a row that stop a real-time run.
    late_after : float
        A sample is late when its write goes out more than this share of Ts after its slot.
    """

    name: str
    source: str
    usb: UsbSettings
    logic_version: int | None
    application: str | None
    encoders: dict[str, EncoderAxis]
    motors: dict[str, Motor]
    switches: tuple[Switch, ...]
    pin_mode: int
    pin_direction: int
    max_late_in_row: int
    late_after: float

    # -- frames ---------------------------------------------------------------------------
    def base_command(self, reset_encoders: bool = False) -> WriteCommand:
        """The write frame's static part with every motor at 0 V (the safe frame).

        ``reset_encoders`` holds the reset bits of the profile's encoders at 1.
        """
        widths = [0] * N_PWM
        mode = [False] * N_PWM
        pres = [0] * N_PWM
        out = 0
        for m in self.motors.values():
            widths[m.pwm_channel] = m.stop_width
            mode[m.pwm_channel] = m.pwm_bits == 12
            pres[m.pwm_channel] = m.prescaler
        reset = 0
        if reset_encoders:
            for e in self.encoders.values():
                reset |= 1 << e.channel
        return WriteCommand(pwm_width=tuple(widths), pwm_mode12=tuple(mode),
                            pwm_prescaler=tuple(pres), dio_mode=self.pin_mode,
                            dio_direction=self.pin_direction, dio_output=out,
                            encoder_reset=reset)

    def command(self, base: WriteCommand, u: tuple[float, float]) -> WriteCommand:
        """``base`` with the widths and direction bits of the voltages ``u = (u_x, u_l)``."""
        widths = list(base.pwm_width)
        out = base.dio_output
        for m, volts in zip(self._motor_list, u):
            widths[m.pwm_channel], level = m.encode(volts)
            if m.direction_bit is not None:
                bit = 1 << m.direction_bit
                out = (out | bit) if level else (out & ~bit)
        return base._replace(pwm_width=tuple(widths), dio_output=out)

    @cached_property
    def _motor_list(self) -> tuple[Motor, Motor]:
        return self.motors["x"], self.motors["l"]

    def voltages(self, cmd: WriteCommand) -> tuple[float, float]:
        """The voltages ``(u_x, u_l)`` a write command applies (the board's side)."""
        out = []
        for name in MOTORS:
            m = self.motors[name]
            level = bool((cmd.dio_output >> m.direction_bit) & 1) \
                if m.direction_bit is not None else m.positive_level
            out.append(m.decode(cmd.pwm_width[m.pwm_channel], level))
        return out[0], out[1]

    def is_safe(self, cmd: WriteCommand) -> bool:
        """Every PWM width of the frame is its stop width (0 with the direction-bit encoding)."""
        stop = {m.pwm_channel: m.stop_width for m in self.motors.values()}
        return all(w == stop.get(i, 0) for i, w in enumerate(cmd.pwm_width))

    def active_switches(self, inputs: int) -> list[str]:
        """Names of the switches active in the digital input word."""
        return [s.name for s in self.switches if s.active(inputs)]

    def pwm_steps(self) -> tuple[float, float]:
        """Volts per width step of the x and l motors."""
        return self.motors["x"].step, self.motors["l"].step

    def resolution(self) -> tuple[float, float, float]:
        """Metres / radians per count of x, l, theta."""
        return tuple(self.encoders[a].per_count for a in AXES)  # type: ignore[return-value]


# ---------------------------------------------------------------------- loading
def default_profile_path() -> Path:
    """The committed profile of the INTECO crane in 2-D use (package data)."""
    return Path(str(resources.files(__package__).joinpath("profiles/inteco_2d.toml")))


def default_profile() -> Profile:
    """:func:`load_profile` of :func:`default_profile_path`."""
    return load_profile(default_profile_path())


def _encoder(doc: Document, axis: str) -> EncoderAxis:
    t = doc.table(axis, required=True)
    channel = t.integer("channel", required=True, min=0, max=N_ENCODERS - 1)
    if t.has("per_count"):
        per = t.number("per_count", min=0, min_exclusive=True, max=1.0)  # m or rad a count
        for key in ("counts_per_rev", "pulley_radius_m"):
            if t.has(key):
                raise t.error(key, "give either per_count or counts_per_rev (with "
                                   "pulley_radius_m for x and l), not both")
    else:
        n = t.integer("counts_per_rev", required=True, min=1, max=UINT32_MAX)
        if axis == "theta":
            per = 2 * math.pi / n  # the same expression as CraneParams.resolution
        else:
            r = t.number("pulley_radius_m", required=True, min=0, min_exclusive=True,
                         max=ROPE_MAX_M)
            per = 2 * math.pi * r / n
    sign = t.integer("sign", 1)
    if sign not in (1, -1):
        raise t.error("sign", f"must be 1 or -1, got {sign}")
    t.done()
    return EncoderAxis(channel, per, sign)


def _motor(doc: Document, axis: str) -> Motor:
    t = doc.table(axis, required=True)
    channel = t.integer("pwm_channel", required=True, min=0, max=N_PWM - 1)
    prescaler = t.integer("prescaler", 0, min=0, max=0xFFFF)
    bits = t.integer("pwm_bits", 12)
    if bits not in (8, 12):
        raise t.error("pwm_bits", f"must be 8 or 12, got {bits}")
    encoding = t.string("sign_encoding", required=True, choices=("direction_bit", "offset"))
    direction: int | None = None
    offset = 0
    if encoding == "direction_bit":
        direction = t.integer("direction_bit", required=True, min=0, max=_DIO_BITS - 1)
        level = t.boolean("positive_level", True)
    else:
        offset = t.integer("offset_zero", 1 << (bits - 1), min=1, max=(1 << bits) - 2)
        level = True
    volts = t.number("volts_full_scale", required=True, min=0, min_exclusive=True,
                     max=VOLTAGE_MAX_V)
    polarity = t.integer("polarity", 1)
    if polarity not in (1, -1):
        raise t.error("polarity", f"must be 1 or -1, got {polarity}")
    stop = t.integer("stop_width", offset, min=0, max=(1 << bits) - 1)
    t.done()
    return Motor(channel, prescaler, bits, encoding, direction, level, offset,  # type: ignore
                 volts, polarity, stop)


def load_profile(path: str | Path) -> Profile:
    """Read and check a profile file (TOML, or JSON by suffix).

    Raises
    ------
    crane_servo.files.document.FileError
        ``FILE: FIELD: RULE`` for the first field that is missing, of the wrong type, out of
        range, unknown (with the nearest known key), or in conflict with another (two axes
        on one encoder, two motors on one PWM channel or one direction bit).
    """
    doc = read_document(path)
    name = doc.string("name", required=True)
    u = doc.table("usb", required=True)
    usb = UsbSettings(u.integer("vendor_id", required=True, min=0, max=0xFFFF),
                      u.integer("product_id", required=True, min=0, max=0xFFFF),
                      u.integer("out_endpoint", 0x02, min=0x01, max=0x0F),
                      u.integer("in_endpoint", 0x84, min=0x81, max=0x8F),
                      u.integer("interface", 0, min=0, max=255),
                      u.integer("timeout_ms", 100, min=1, max=10_000))
    u.done()
    b = doc.table("board")
    version = b.integer("logic_version", -1, min=-1, max=0xFFFF)
    application = b.string("application", "")
    if len(application) > 6:
        raise b.error("application", f"is at most 6 characters, got {application!r}")
    b.done()
    e = doc.table("encoders", required=True)
    encoders = {axis: _encoder(e, axis) for axis in AXES}
    e.done()
    m = doc.table("motors", required=True)
    motors = {axis: _motor(m, axis) for axis in MOTORS}
    m.done()
    seen: dict[int, str] = {}
    for axis in AXES:
        ch = encoders[axis].channel
        if ch in seen:
            raise e.error(f"{axis}.channel", f"encoder {ch} is already {seen[ch]}'s")
        seen[ch] = axis
    pwm: dict[int, str] = {}
    bits: dict[int, str] = {}
    for axis in MOTORS:
        mo = motors[axis]
        if mo.pwm_channel in pwm:
            raise m.error(f"{axis}.pwm_channel", f"PWM {mo.pwm_channel} is already "
                                                 f"{pwm[mo.pwm_channel]}'s")
        pwm[mo.pwm_channel] = axis
        if mo.direction_bit is not None:
            if mo.direction_bit in bits:
                raise m.error(f"{axis}.direction_bit", f"bit {mo.direction_bit} is already "
                                                       f"{bits[mo.direction_bit]}'s")
            bits[mo.direction_bit] = axis
    switches = []
    names: set[str] = set()
    for s in doc.tables("switch"):
        sw = Switch(s.string("name", required=True), s.integer("bit", required=True, min=0,
                                                               max=31),
                    s.string("active", "high", choices=("high", "low")) == "high")
        if sw.name in names:
            raise s.error("name", f"{sw.name!r} is given twice")
        names.add(sw.name)
        s.done()
        switches.append(sw)
    d = doc.table("digital")
    direction_mask = sum(1 << b_ for b_ in bits)
    pin_mode = d.integer("pin_mode", 0, min=0, max=(1 << _DIO_BITS) - 1)
    pin_direction = d.integer("pin_direction", direction_mask, min=0,
                              max=(1 << _DIO_BITS) - 1)
    d.done()
    lp = doc.table("loop")
    max_late = lp.integer("max_late_in_row", 3, min=1, max=UINT32_MAX)
    late_after = lp.number("late_after", 1.0, min=0, min_exclusive=True, max=1000.0)  # of Ts
    lp.done()
    doc.done()
    return Profile(name, str(path), usb, None if version < 0 else version,
                   application or None, encoders, motors, tuple(switches), pin_mode,
                   pin_direction, max_late, late_after)
