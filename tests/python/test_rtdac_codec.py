"""RT-DAC/USB2 frame codec: frames built byte by byte from docs/guides/rtdac.md."""

from __future__ import annotations

import numpy as np
import pytest

from crane_servo.links.rtdac.backends import MemoryBackend
from crane_servo.links.rtdac.codec import (FRAME_BYTES, N_AD, N_DA, N_PWM, READ_REQUEST,
                                           FrameError, ReadFrame, WriteCommand, count_delta,
                                           decode_write, encode_read, encode_write)


def _put(buf: bytearray, word: int, value: int) -> None:
    """Word ``word`` little-endian: byte 2i = low, 2i+1 = high (the note's rule)."""
    buf[2 * word] = value & 0xFF
    buf[2 * word + 1] = value >> 8


def test_read_frame_parsed_from_hand_built_bytes():
    b = bytearray(FRAME_BYTES)
    _put(b, 0, 0x0103)
    # application "CRANE3" = (w3 hi, w3 lo, w2 hi, w2 lo, w1 hi, w1 lo)
    b[7], b[6], b[5], b[4], b[3], b[2] = b"CRANE3"
    _put(b, 4, 0x0101)
    _put(b, 5, 0x2024)
    _put(b, 6, 0x1055)   # PWM 5, encoders 5, with index 0, timers 1
    _put(b, 7, 0x2301)   # counters 1, timer-counters 0, generators 3, freq. meters 2
    _put(b, 8, 0x0004)   # chronos 4
    _put(b, 16, 0x0005)  # inputs lo
    _put(b, 17, 0x8000)  # inputs hi
    _put(b, 23, 0xBEEF)  # PWM 1 prescaler
    _put(b, 24, 0x0001)  # PWM 1 12-bit
    _put(b, 25, 0xF123)  # PWM 1 width: 12 bits
    _put(b, 50, 0x0004)  # encoder 2 reset bit
    _put(b, 57, 0xFFFE)  # encoder 2 counter lo
    _put(b, 58, 0xFFFF)  # encoder 2 counter hi
    _put(b, 53 + 14, 0x5678)
    _put(b, 54 + 14, 0x1234)  # encoder 7
    _put(b, 201, 0x0700)  # A/D gain of channel 6 (word 201, bits 8-10)
    _put(b, 207, 0x1ABC)  # A/D 3: busy + 0xABC
    _put(b, 221, 0xFFFF)  # D/A 1: 14 bits
    f = ReadFrame.parse(bytes(b))
    assert f.logic_version == 0x0103
    assert f.application == "CRANE3"
    assert f.synthesis_date == 0x20240101
    c = f.config
    assert (c.pwm, c.encoder, c.encoder_index, c.timer) == (5, 5, 0, 1)
    assert (c.counter, c.timer_counter, c.generator, c.frequency_meter, c.chrono) == (1, 0, 3, 2, 4)
    assert f.dio_input == 0x80000005
    assert f.pwm_prescaler[1] == 0xBEEF and f.pwm_mode12.tolist() == [False, True] + [False] * 6
    assert f.pwm_width[1] == 0x123
    assert f.encoder_reset == 0b100
    assert f.encoder_counts[2] == 0xFFFFFFFE and f.encoder_counts[7] == 0x12345678
    assert f.encoder_counts[0] == 0
    assert f.ad_gain[6] == 7 and f.ad_gain.sum() == 7
    assert f.ad_value[3] == 0xABC and f.ad_busy.tolist() == [False] * 3 + [True] + [False] * 12
    assert f.da[1] == 0x3FFF


def test_encode_read_round_trips_every_field_at_its_limit():
    counts = [0, 1, 0xFFFFFFFF, 0x80000000, 0x7FFFFFFF, 2, 3, 0x12345678]
    data = encode_read(version=0xFFFF, application="ABCDEF", synthesis_date=0xFFFFFFFF,
                       config=(15,) * 9, dio=(0xFFFFFFFF, 1, 2, 0x80000001),
                       pwm_prescaler=(0xFFFF,) * N_PWM, pwm_mode12=(True,) * N_PWM,
                       pwm_width=(0x0FFF,) * N_PWM, encoder_bits=(0xFF, 1, 2),
                       encoder_counts=counts, ad_value=(0x1FFF,) * N_AD, da=(0x3FFF,) * N_DA)
    f = ReadFrame.parse(data)
    assert f.logic_version == 0xFFFF and f.application == "ABCDEF"
    assert f.synthesis_date == 0xFFFFFFFF and tuple(f.config) == (15,) * 9
    assert (f.dio_mode, f.dio_direction, f.dio_output, f.dio_input) == (0xFFFFFFFF, 1, 2,
                                                                         0x80000001)
    assert f.encoder_counts.tolist() == counts
    assert f.pwm_width.tolist() == [4095] * N_PWM and f.pwm_prescaler.tolist() == [0xFFFF] * 8
    assert f.ad_busy.all() and (f.ad_value == 0xFFF).all() and (f.da == 0x3FFF).all()


def test_write_frame_is_byte_exact():
    cmd = WriteCommand(pwm_width=(4095, 7) + (0,) * 6, pwm_mode12=(True, False) + (True,) * 6,
                       pwm_prescaler=(0x8001, 0x7FFF) + (0,) * 6,
                       dio_output=(1 << 25) | (1 << 14) | 1, dio_direction=0b11,
                       encoder_reset=0b101, ad_gain=(0,) * 5 + (7,) + (0,) * 10,
                       da=(0x3FFF,) + (0,) * 15)
    want = bytearray(FRAME_BYTES)
    want[0:2] = b"\x0f\x8f"                   # the header replaces word 0
    want[24:26] = b"\x03\x00"                 # w12: direction bits 0-14
    want[28:30] = b"\x01\x40"                 # w14: output bits 0 and 14
    want[30:32] = b"\x00\x04"                 # w15: output bit 25 -> bit 10 of the odd word
    want[40:42] = b"\x01\x00"                 # w20: prescaler bits 0-14
    want[42:44] = b"\x03\x00"                 # w21: mode (bit 1) | prescaler bit 15 (bit 0)
    want[44:46] = b"\xff\x0f"                 # w22: width
    want[46:48] = b"\xff\x7f"                 # w23: PWM 1 prescaler 0x7FFF
    want[48:50] = b"\x00\x00"                 # w24: 8-bit mode, prescaler bit 15 clear
    want[50:52] = b"\x07\x00"                 # w25: width 7
    for i in range(2, 8):
        want[2 * (21 + 3 * i)] = 0x02         # 12-bit mode bits of PWM 2-7
    want[100:102] = b"\x05\x00"               # w50: encoder resets 0 and 2
    want[402:404] = b"\x70\x00"               # w201: A/D gain 5 = bits 4-6
    want[440:442] = b"\xff\x3f"               # w220: D/A 0
    assert encode_write(cmd) == bytes(want)
    assert decode_write(bytes(want)) == cmd


def test_every_write_word_carries_15_bits():
    top = WriteCommand(pwm_width=(4095,) * 8, pwm_prescaler=(0xFFFF,) * 8,
                       dio_mode=(1 << 26) - 1, dio_direction=(1 << 26) - 1,
                       dio_output=(1 << 26) - 1, encoder_reset=0xFF, encoder_index_active=0xFF,
                       encoder_index_invert=0xFF, timer_counter_reset=7, timer_counter_mode=7,
                       ad_gain=(7,) * 16, da=(0x3FFF,) * 16)
    data = encode_write(top)
    words = np.frombuffer(data, "<u2")
    assert not (words[1:] & 0x8000).any()
    assert decode_write(data) == top


@pytest.mark.parametrize("field, value, text", [
    ("pwm_width", (4096,) + (0,) * 7, "pwm_width[0] = 4096"),
    ("pwm_width", (-1,) + (0,) * 7, "pwm_width[0] = -1"),
    ("pwm_prescaler", (0,) * 7 + (0x10000,), "pwm_prescaler[7]"),
    ("dio_output", 1 << 26, "dio_output"),
    ("encoder_reset", 0x100, "encoder_reset"),
    ("timer_counter_mode", 8, "timer_counter_mode"),
    ("ad_gain", (8,) + (0,) * 15, "ad_gain[0]"),
    ("da", (0,) * 15 + (0x4000,), "da[15]"),
    ("pwm_width", (1.5,) + (0,) * 7, "must be an integer"),
    ("pwm_width", (0,) * 7, "needs 8 values"),
])
def test_a_value_that_does_not_fit_is_refused(field, value, text):
    with pytest.raises(FrameError, match=text.replace("[", r"\[").replace("]", r"\]")):
        encode_write(WriteCommand(**{field: value}))


def test_8_bit_mode_width_refused_above_255():
    cmd = WriteCommand(pwm_width=(255,) + (0,) * 7, pwm_mode12=(False,) * 8)
    assert decode_write(encode_write(cmd)).pwm_width[0] == 255
    with pytest.raises(FrameError, match="8-bit"):
        encode_write(WriteCommand(pwm_width=(256,) + (0,) * 7, pwm_mode12=(False,) * 8))


def test_wrong_lengths_headers_and_top_bits_are_refused():
    good = encode_write(WriteCommand())
    for data in (good[:-1], good + b"\x00", b""):
        with pytest.raises(FrameError, match="bytes, not 504"):
            ReadFrame.parse(data)
        with pytest.raises(FrameError, match="bytes, not 504"):
            decode_write(data)
    with pytest.raises(FrameError, match="starts"):
        decode_write(b"\x00\x00" + good[2:])
    bad = bytearray(good)
    bad[2 * 100 + 1] = 0x80
    with pytest.raises(FrameError, match="word 100"):
        decode_write(bytes(bad))


def test_a_refused_frame_is_never_sent():
    sent = []
    backend = MemoryBackend(lambda d: sent.append(d) or d[:2])
    backend.open()
    with pytest.raises(FrameError, match="not sent"):
        backend.write(encode_write(WriteCommand())[:500])
    assert sent == []
    backend.write(encode_write(WriteCommand()))
    assert len(sent) == 1 and sent[0][2:4] == b"\x0f\x8f"
    assert READ_REQUEST == bytes.fromhex("ff8f0000")


def test_counter_difference_wraps_modulo_2_32():
    assert count_delta(5, 0xFFFFFFFE) == 7          # up through the wrap
    assert count_delta(0xFFFFFFF0, 3) == -19        # down through zero
    assert count_delta(0x7FFFFFFF, 0) == 0x7FFFFFFF
    assert count_delta(0x80000000, 0) == -0x80000000
    counts = np.array([0, 0xFFFFFFFF], dtype=np.uint32)
    f = ReadFrame.parse(encode_read(encoder_counts=[int(counts[1])] + [0] * 7))
    assert count_delta(int(f.encoder_counts[0]), 0) == -1
