/*
 * The configuration hash of the hello reply (docs/serial_protocol.md, "Configuration hash"):
 * FNV-1a 64 over the canonical serialisation of a cs_config_d, every field in its declaration
 * order (crane_servo.h; the axes nested, travel then hoist), a double as its IEEE-754 binary64
 * bit pattern in 8 bytes little-endian, a uint32_t / int32_t as 4 bytes little-endian two's
 * complement: 280 bytes for the layout of protocol version 1; a configuration in the enhanced
 * mode (mode != 0) appends mode and its 13 enhanced gains (108 bytes), so the paper's
 * configurations hash as before. The firmware hashes the double
 * configuration it was built from (crane_servo_gains_d), whatever its scalar; the harness
 * hashes a ControllerConfig the same way (python/crane_servo/links/serial/config_hash.py).
 *
 * A constant expression: constexpr std::uint64_t h = config_hash(crane_servo_gains_d);
 */
#ifndef CRANE_SERVO_WIRE_CONFIG_HASH_HPP
#define CRANE_SERVO_WIRE_CONFIG_HASH_HPP

#include <cstddef>
#include <cstdint>

#include "crane_servo/crane_servo.h"

namespace crane_servo {
namespace wire {

inline constexpr std::uint64_t kFnv64Offset = 0xCBF29CE484222325ull;
inline constexpr std::uint64_t kFnv64Prime = 0x00000100000001B3ull;
inline constexpr std::size_t kConfigHashBytes = 7u * 8u + 3u * 4u + 2u * 13u * 8u + 4u; /* 280 */

class Fnv1a64 {
public:
    constexpr void byte(std::uint8_t b) { h_ = (h_ ^ b) * kFnv64Prime; }
    constexpr void u64(std::uint64_t v) {
        for (int i = 0; i < 8; ++i) {
            byte(static_cast<std::uint8_t>(v >> (8 * i)));
        }
    }
    constexpr void u32(std::uint32_t v) {
        for (int i = 0; i < 4; ++i) {
            byte(static_cast<std::uint8_t>(v >> (8 * i)));
        }
    }
    constexpr void f64(double v) { u64(__builtin_bit_cast(std::uint64_t, v)); }
    constexpr void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
    constexpr std::uint64_t value() const { return h_; }

private:
    std::uint64_t h_ = kFnv64Offset;
};

constexpr void hash_axis(Fnv1a64& h, const cs_axis_config_d& a) {
    const double v[13] = {a.a,      a.b,      a.bd,    a.k_pos,     a.k_vel,
                          a.l_pos,  a.l_vel,  a.c,     a.alpha1,    a.alpha2,
                          a.u_max,  a.accel_max, a.speed_max};
    for (double x : v) {
        h.f64(x);
    }
}

constexpr std::uint64_t config_hash(const cs_config_d& c) {
    Fnv1a64 h;
    h.f64(c.ts);
    h.f64(c.mass);
    h.f64(c.gravity);
    h.f64(c.k_theta);
    h.f64(c.rope_min);
    h.f64(c.rope_max);
    h.f64(c.swing_limit);
    h.u32(c.n_final);
    h.u32(c.n_correction);
    h.i32(c.enforce_passivity);
    hash_axis(h, c.travel);
    hash_axis(h, c.hoist);
    h.i32(c.correction);
    if (c.mode != 0) {
        const cs_enhanced_d& e = c.enhanced;
        const double v[13] = {e.obs_theta,    e.obs_omega,    e.k_angle,     e.k_rate,
                              e.k_excursion,  e.k_excursion_rate, e.travel_l_pos,
                              e.travel_l_vel, e.travel_l_dist, e.hoist_l_pos, e.hoist_l_vel,
                              e.hoist_l_dist, e.dist_max};
        h.i32(c.mode);
        for (double x : v) {
            h.f64(x);
        }
    }
    return h.value();
}

}  // namespace wire
}  // namespace crane_servo

#endif
