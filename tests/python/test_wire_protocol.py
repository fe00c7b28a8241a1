"""The serial HIL protocol in Python (crane_servo.links.serial) against the firmware's C++
implementation (include/crane_servo/wire/, through tests/wire/wire_tool.cpp): for every
message type the frames are byte-identical both ways, the configuration hash of the paper's
configuration is the same on both sides, and every 1-bit error of every frame is caught."""

from __future__ import annotations

import random
import struct
import subprocess
from pathlib import Path

import pytest
from cobs import cobs

from crane_servo.errors import ProtocolError
from crane_servo.links.serial import (
    MAX_ENCODED_FRAME,
    Ack,
    Command,
    FrameReader,
    HelloReply,
    HelloRequest,
    Measurement,
    Reset,
    StartMove,
    Telemetry,
    TelemetryRequest,
    config_hash,
    decode_raw,
    encode_frame,
)
from crane_servo.links.serial.protocol import MsgType, crc32c
from crane_servo.target.pil import default_config
from crane_servo.target.tools import require_tool, source_dir


@pytest.fixture(scope="module")
def wire_tool() -> Path:
    """Build tests/wire (the C++ side's CLI) into build/wire-tool, as images.py builds
    firmware."""
    root = source_dir(Path(__file__).parent)
    build = root / "build" / "wire-tool"
    cmake = require_tool("cmake")
    for cmd in ([cmake, "-S", str(root / "tests" / "wire"), "-B", str(build),
                 "-DCMAKE_BUILD_TYPE=Release"], [cmake, "--build", str(build), "-j", "2"]):
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    return build / "wire_tool"


def f32(x: float) -> float:
    """x rounded to float32 (what the wire carries)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def bits(x: float) -> int:
    return struct.unpack("<I", struct.pack("<f", x))[0]


def flat(message: object) -> list[str]:
    """The tool's field list: the spec's field order, a float as its bit pattern."""
    m = message
    if isinstance(m, (HelloRequest, TelemetryRequest)):
        return []
    if isinstance(m, HelloReply):
        name = m.board.encode("latin-1").ljust(16, b"\0").hex()
        return [str(v) for v in (m.protocol_version, m.scalar, m.capabilities, m.ts_us,
                                 m.cycle_hz, m.config_hash, *map(bits, m.resolution))] + [name]
    if isinstance(m, Reset):
        return [str(v) for v in (bits(m.x0), bits(m.l0), m.watchdog_us, m.pacing)]
    if isinstance(m, StartMove):
        return [str(v) for v in (bits(m.x_target), bits(m.l_target), m.hoist_zone)]
    if isinstance(m, Measurement):
        return [str(c & 0xFFFFFFFF) for c in m.counts]
    if isinstance(m, Ack):
        return [str(v) for v in (m.acked_type, m.status, m.acked_seq, m.faults)]
    if isinstance(m, Command):
        return [str(v) for v in (*map(bits, m.u), m.faults, m.step_cycles, m.flags,
                                 m.echo_seq, m.status, m.phase)]
    assert isinstance(m, Telemetry)
    return [str(v) for v in (m.reason, m.faults, m.frames_ok, m.crc_errors, m.cobs_errors,
                             m.oversize, m.malformed, m.seq_gaps, m.duplicates,
                             m.watchdog_trips, m.steps, m.max_step_cycles)]


def random_messages(rng: random.Random) -> list[object]:
    """One message of every type with random field values (floats exact in float32)."""
    u32 = lambda: rng.getrandbits(32)  # noqa: E731
    fl = lambda: f32(rng.uniform(-30.0, 30.0))  # noqa: E731
    return [
        HelloRequest(),
        TelemetryRequest(),
        HelloReply(1, rng.randrange(3), rng.getrandbits(16), u32(), u32(), rng.getrandbits(64),
                   (fl(), fl(), fl()), "".join(rng.choice("abc-0189") for _ in range(
                       rng.randrange(1, 17)))),
        Reset(fl(), fl(), u32(), rng.randrange(256)),
        StartMove(fl(), fl(), rng.randrange(256)),
        Measurement(tuple(rng.randrange(-2**31, 2**31) for _ in range(3))),
        Ack(rng.randrange(256), rng.randrange(256), rng.getrandbits(16), u32()),
        Command((fl(), fl()), u32(), u32(), rng.getrandbits(16), rng.getrandbits(16),
                rng.randrange(256), rng.randrange(256)),
        Telemetry(rng.randrange(256), *(u32() for _ in range(11))),
    ]


def test_frames_are_byte_identical_both_ways(wire_tool: Path) -> None:
    rng = random.Random(8)
    stream = b""
    expected: list[str] = []
    for round_ in range(20):
        for seq, m in enumerate(random_messages(rng), start=round_ * 16):
            ours = encode_frame(m, seq)  # type: ignore[arg-type]
            theirs = subprocess.run([str(wire_tool), "encode", str(int(m.TYPE)), str(seq),  # type: ignore[attr-defined]
                                     *flat(m)], capture_output=True, text=True, check=True)
            assert bytes.fromhex(theirs.stdout.strip()) == ours, m
            frames = FrameReader().feed(ours)
            assert frames == [(seq, m)]
            stream += ours
            expected.append(" ".join([str(int(m.TYPE)), str(seq), *flat(m)]))  # type: ignore[attr-defined]
    # Python-encoded frames, one stream through the C++ FrameReader: the same fields back.
    proc = subprocess.run([str(wire_tool), "decode"], input=stream.hex(), capture_output=True,
                          text=True, check=True)
    lines = proc.stdout.strip().splitlines()
    assert lines[:-1] == expected
    assert lines[-1] == f"stats {len(expected)} 0 0 0 0 0 {len(stream)}"


def test_garbage_and_corruption_are_counted_alike(wire_tool: Path) -> None:
    """Garbage, a lost byte and a flipped bit: both readers yield the same frames and the
    same counters."""
    rng = random.Random(81)
    good = [encode_frame(m, i) for i, m in enumerate(random_messages(rng))]  # type: ignore[arg-type]
    lost = good[5][:6] + good[5][7:]
    flipped = bytearray(good[7])
    flipped[3] ^= 0x10
    stream = (b"\x13\x37\x99" + b"\0" + good[0] + lost + good[1] + bytes(flipped) + good[2]
              + bytes(range(1, 200)) + b"\0" + good[3])
    reader = FrameReader()
    ours = reader.feed(stream)
    assert [f.message for f in ours] == [decode_raw(cobs.decode(g[:-1])).message
                                         for g in (good[0], good[1], good[2], good[3])]
    proc = subprocess.run([str(wire_tool), "decode"], input=stream.hex(), capture_output=True,
                          text=True, check=True)
    lines = proc.stdout.strip().splitlines()
    assert len(lines) - 1 == len(ours) == 4
    s = reader.stats
    assert lines[-1] == (f"stats {s.frames_ok} {s.crc_errors} {s.cobs_errors} {s.oversize} "
                         f"{s.malformed} {s.bad_version} {s.bytes}")
    assert s.resyncs == 4  # the garbage, the lost byte, the flipped bit, the long run


def test_config_hash_equal_on_both_sides(wire_tool: Path) -> None:
    """The firmware's compiled configuration (firmware_sim/config/crane_servo_gains.h) and the
    configuration of its gains.json hash to the same value; another gain does not."""
    from crane_servo.target.image_gains import image_config

    theirs = subprocess.run([str(wire_tool), "config-hash"], capture_output=True, text=True,
                            check=True).stdout.strip()
    config = image_config(source_dir() / "firmware_sim" / "config")
    assert int(theirs, 16) == config_hash(config)
    assert config_hash(config.replace(k_theta=config.k_theta * (1 + 2**-52))) != config_hash(config)


def test_the_enhanced_mode_and_its_gains_are_hashed_the_papers_mode_as_before() -> None:
    """A board built for the paper's law must not pass for one built for the enhanced mode."""
    import dataclasses

    from crane_servo.types.config import ControllerMode

    config = default_config()
    stray = config.replace(enhanced=dataclasses.replace(config.enhanced, k_angle=1.0))
    assert config_hash(stray) == config_hash(config)  # unused in the paper's mode: unhashed
    enhanced = config.replace(mode=ControllerMode.ENHANCED)
    assert config_hash(enhanced) != config_hash(config)
    more = enhanced.replace(enhanced=dataclasses.replace(enhanced.enhanced, dist_max=1.0))
    assert config_hash(more) != config_hash(enhanced)


def test_crc_is_crc32c() -> None:
    assert crc32c(b"123456789") == 0xE3069283  # CRC-32/ISCSI check value
    assert crc32c(bytes(32)) == 0x8A9136AA  # RFC 3720 B.4


def test_every_one_bit_error_in_every_frame_is_detected() -> None:
    rng = random.Random(3)
    follow = encode_frame(Measurement((1, 2, 3)), 999)
    checked = 0
    for seq, m in enumerate(random_messages(rng)):
        frame = encode_frame(m, seq)  # type: ignore[arg-type]
        assert len(frame) <= MAX_ENCODED_FRAME
        for bit in range(8 * len(frame)):
            corrupt = bytearray(frame)
            corrupt[bit // 8] ^= 1 << (bit % 8)
            got = FrameReader().feed(bytes(corrupt) + follow)
            assert all(f == (999, Measurement((1, 2, 3))) for f in got), (m, bit)
            checked += 1
    assert checked == 8 * (10 + 10 + 58 + 26 + 22 + 22 + 18 + 32 + 58)


def test_values_that_do_not_fit_are_refused() -> None:
    with pytest.raises(ProtocolError):
        encode_frame(Measurement((2**31, 0, 0)), 0)
    with pytest.raises(ProtocolError):
        encode_frame(HelloReply(1, 1, 0, 0, 0, 0, (0.0, 0.0, 0.0), "x" * 17), 0)
    with pytest.raises(ProtocolError):
        encode_frame(Ack(0, 0, 0, 0), 2**16)


def test_message_types_match_the_spec() -> None:
    assert {int(t) for t in MsgType} == {0x01, 0x02, 0x03, 0x04, 0x05, 0x81, 0x82, 0x84, 0x85}
