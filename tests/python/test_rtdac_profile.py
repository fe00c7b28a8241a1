"""RT-DAC crane profile: the committed default, the PWM/encoder conversions, refusals."""

from __future__ import annotations

import math

import pytest

from crane_servo.files.document import FileError
from crane_servo.links.rtdac.profile import (default_profile, default_profile_path,
                                             load_profile)
from crane_servo.model.params import paper_crane


def test_default_profile_is_the_papers_crane():
    p = default_profile()
    # metres per count exactly the simulation's 2 pi R_p / 4096 (Table I), so that the
    # simulated board and `crane-servo paper` read the same counts
    assert p.resolution() == paper_crane().resolution
    assert p.pwm_steps() == (24.0 / 4095, 24.0 / 4095)  # 12-bit, 24 V full scale
    assert p.usb.out_endpoint == 0x02 and p.usb.in_endpoint == 0x84
    assert p.logic_version == 0x0103
    assert {s.name for s in p.switches} == {"x_limit", "l_limit", "thermal"}
    safe = p.base_command()
    assert safe.all_pwm_zero and p.is_safe(safe)


def test_direction_bit_encoding_quantises_to_24_V_over_4095():
    m = default_profile().motors["x"]
    q = 24.0 / 4095
    assert m.encode(24.0) == (4095, True) and m.encode(100.0) == (4095, True)
    assert m.encode(-24.0) == (4095, False)
    assert m.encode(0.0) == (0, True)
    assert m.encode(1.0) == (round(1.0 / q), True)
    for u in (-23.3, -1e-3, 0.5 * q, 1.5 * q, 7.77):
        n, level = m.encode(u)
        assert abs(m.decode(n, level) - u) <= q / 2  # the quantisation error is half a step


def test_offset_encoding_puts_0_V_at_2048(tmp_path):
    text = default_profile_path().read_text().replace(
        'sign_encoding = "direction_bit"\ndirection_bit = 0\npositive_level = true\n'
        'volts_full_scale = 24.0\npolarity = 1',
        'sign_encoding = "offset"\nvolts_full_scale = 24.0\npolarity = -1', 1)
    path = tmp_path / "offset.toml"
    path.write_text(text)
    m = load_profile(path).motors["x"]
    assert m.offset_zero == 2048 and m.step == 24.0 / 2047 and m.stop_width == 2048
    assert m.encode(0.0)[0] == 2048
    assert m.encode(-24.0)[0] == 4095 and m.encode(24.0)[0] == 1  # polarity -1
    assert m.decode(4095, True) == -24.0


def _refused(tmp_path, old: str, new: str, match: str) -> None:
    text = default_profile_path().read_text()
    assert old in text
    path = tmp_path / "p.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(FileError, match=match):
        load_profile(path)


@pytest.mark.parametrize("old, new, match", [
    ("channel = 2", "channel = 0", r"encoders.l.channel: encoder 0 is already x's"),
    ("channel = 3", "channel = 8", r"encoders.theta.channel: must be in \[0, 7\]"),
    ("pwm_channel = 1", "pwm_channel = 0", r"motors.l.pwm_channel: PWM 0 is already x's"),
    ("direction_bit = 1", "direction_bit = 0", r"motors.l.direction_bit: bit 0"),
    ("pwm_bits = 12", "pwm_bits = 10", r"motors.x.pwm_bits: must be 8 or 12"),
    ("polarity = 1", "polarity = 2", r"motors.x.polarity: must be 1 or -1"),
    ("sign = 1", "sign = 0", r"encoders.x.sign: must be 1 or -1"),
    ('sign_encoding = "direction_bit"', 'sign_encoding = "direction"',
     r"motors.x.sign_encoding: must be one of .*did you mean 'direction_bit'"),
    ("volts_full_scale = 24.0", "volts_full_scale = 0.0", r"motors.x.volts_full_scale: must be >"),
    ("pulley_radius_m = 0.0375", "pulley_radius = 0.0375",
     r"encoders.x.pulley_radius_m: is required"),
    ("timeout_ms = 100", "timeout_ms = 100\ntimeot = 1", r"usb.timeot: unknown key.*'timeout_ms'"),
    ("vendor_id = 0x04B4", "vendor_id = 0x1FFFF", r"usb.vendor_id: must be in"),
    ("bit = 2", "bit = 32", r"switch\[2\].bit: must be in"),
    ('name = "thermal"', 'name = "x_limit"', r"switch\[2\].name: 'x_limit' is given twice"),
    ("max_late_in_row = 3", "max_late_in_row = 0", r"loop.max_late_in_row: must be in"),
    ('application = ""', 'application = "TOOLONG"', r"board.application: is at most 6"),
])
def test_a_bad_field_is_refused_by_name(tmp_path, old, new, match):
    _refused(tmp_path, old, new, f"p.toml: {match}")


def test_per_count_or_counts_per_rev_not_both(tmp_path):
    _refused(tmp_path, "counts_per_rev = 4096\npulley_radius_m = 0.0375",
             "counts_per_rev = 4096\npulley_radius_m = 0.0375\nper_count = 5.8e-5",
             "encoders.x.counts_per_rev: give either per_count")
    text = default_profile_path().read_text().replace(
        "counts_per_rev = 4096\npulley_radius_m = 0.0375", "per_count = 5.8e-5", 1)
    path = tmp_path / "per.toml"
    path.write_text(text)
    assert load_profile(path).encoders["x"].per_count == 5.8e-5


def test_counts_to_position_puts_home_on_the_encoder_grid():
    e = default_profile().encoders["x"]
    res = e.per_count
    home = 0.05
    c0 = round(home / res)
    assert e.position(0, home) == c0 * res
    assert abs(e.position(0, home) - home) <= res / 2
    assert e.position(-3, home) == (c0 - 3) * res
    assert math.isclose(e.position(10, home) - e.position(0, home), 10 * res)
