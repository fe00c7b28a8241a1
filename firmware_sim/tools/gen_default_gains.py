#!/usr/bin/env python3
"""Write a stand-in ``crane_servo_gains.h`` from the paper's default gains.

The real header comes from the Python code generator (``crane_servo.design`` codegen); this
script only exists so that the firmware builds before that runs, and emits the same layout
(``crane_servo_gains_d`` / ``crane_servo_gains_f`` initialisers of ``cs_config_d`` /
``cs_config_f``, ``CRANE_SERVO_GAINS_TS``), from:

* travel/hoist model by zero-order hold: ``a = exp(-B Ts/J)``, ``b = K (1-a)/B``,
  ``bd = (1-a)/B``;
* K by pole placement per axis: ``b k_vel = 1 + a - (p1+p2)``,
  ``Ts b k_pos = p1 p2 - a + b k_vel`` (travel {0.62, 0.88}, hoist {0.73, 0.74});
* L (predictor observer, C = [1 0]) by pole placement at {0.3, 0.35}:
  ``l_pos = 1 + a - (p1+p2)``, ``Ts l_vel = p1 p2 - (1 - l_pos) a``.

Usage: gen_default_gains.py OUTPUT.h
"""

import math
import struct
import sys

TS = 0.01
SHARED_FIELDS = ("ts", "mass", "gravity", "k_theta", "rope_min", "rope_max", "swing_limit")
AXIS_FIELDS = ("a", "b", "bd", "k_pos", "k_vel", "l_pos", "l_vel", "c", "alpha1", "alpha2",
               "u_max", "accel_max", "speed_max")


def axis(J, B, K, poles, obs_poles, c, alpha1, alpha2, accel, speed, u_max=24.0):
    a = math.exp(-B * TS / J)
    b = K * (1.0 - a) / B
    bd = (1.0 - a) / B
    p1, p2 = poles
    k_vel = (1.0 + a - (p1 + p2)) / b
    k_pos = (p1 * p2 - a + b * k_vel) / (TS * b)
    o1, o2 = obs_poles
    l_pos = 1.0 + a - (o1 + o2)
    l_vel = (o1 * o2 - (1.0 - l_pos) * a) / TS
    return dict(a=a, b=b, bd=bd, k_pos=k_pos, k_vel=k_vel, l_pos=l_pos, l_vel=l_vel, c=c,
                alpha1=alpha1, alpha2=alpha2, u_max=u_max, accel_max=accel, speed_max=speed)


def default_config():
    """The stand-in configuration as a nested dict (crane_servo.config field names)."""
    travel = axis(75e-4, 0.0963, 14e-4, (0.62, 0.88), (0.3, 0.35), 13e-3 * 37.5e-3,
                  23e-4, 21e-4, 0.0225, 0.09)
    hoist = axis(66e-4, 24.55e-2, 14e-4, (0.73, 0.74), (0.3, 0.35), 13e-3 * 13.5e-3,
                 13e-4, 14e-4, 0.05, 0.1)
    shared = dict(ts=TS, mass=0.8, gravity=9.81, k_theta=0.2, rope_min=0.02, rope_max=0.6,
                  swing_limit=math.pi / 2)
    return dict(shared, n_final=900, n_correction=500, enforce_passivity=True,
                travel=travel, hoist=hoist)


def main(argv):
    if len(argv) != 2:
        sys.stderr.write(__doc__)
        return 2
    cfg = default_config()
    travel, hoist = cfg["travel"], cfg["hoist"]
    shared = {k: cfg[k] for k in SHARED_FIELDS}
    f32 = lambda v: repr(float(struct.unpack("<f", struct.pack("<f", v))[0])) + "f"

    def config(lit):
        def ax(d):
            return "{\n" + "".join(f"        {lit(d[k])}, /* {k} */\n" for k in AXIS_FIELDS) + "    }"
        rows = [f"    {lit(shared[k])}, /* {k} */" for k in SHARED_FIELDS]
        rows += ["    900u, /* n_final */", "    500u, /* n_correction */",
                 "    1, /* enforce_passivity */",
                 f"    {ax(travel)}, /* travel */", f"    {ax(hoist)}, /* hoist */"]
        return "{\n" + "\n".join(rows) + "\n}"

    lines = [
        "/*",
        " * Stand-in gains header written by firmware_sim/tools/gen_default_gains.py from the",
        " * paper's parameters (poles K: travel {0.62, 0.88}, hoist {0.73, 0.74}; L: {0.3, 0.35}).",
        " * Same layout as crane_servo.codegen's header, which replaces it.",
        " */",
        "#ifndef CRANE_SERVO_GAINS_H",
        "#define CRANE_SERVO_GAINS_H",
        "",
        '#include "crane_servo/crane_servo.h"',
        "",
        "#ifdef __cplusplus",
        "#define CRANE_SERVO_GAINS_STORAGE inline constexpr",
        "#else",
        "#define CRANE_SERVO_GAINS_STORAGE static const",
        "#endif",
        "",
        f"#define CRANE_SERVO_GAINS_TS {TS!r}",
        "#define CRANE_SERVO_GAINS_N_TRIP 1400u",
        "",
        f"CRANE_SERVO_GAINS_STORAGE cs_config_d crane_servo_gains_d = {config(repr)};",
        "",
        f"CRANE_SERVO_GAINS_STORAGE cs_config_f crane_servo_gains_f = {config(f32)};",
        "",
        "#endif /* CRANE_SERVO_GAINS_H */",
        "",
    ]
    with open(argv[1], "w", encoding="ascii") as f:
        f.write("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
