/* The HIL mode's main loop (see hil_loop.hpp). */
#include "hil_loop.hpp"

#include "hal.h"
#include "hil_session.hpp"
#include "live_loop.hpp"

namespace fw {
namespace {

/* Microseconds since the loop started, from the 32-bit cycle counter: the deltas are summed
 * in 64 bits, so the counter may wrap (POSIX: every 4.3 s; mps2: 172 s) as long as it is read
 * once per wrap, which the loop does on every turn. */
class MicroClock {
public:
    MicroClock() : hz_(hal_cycle_hz()), last_(hal_cycle_counter()) {}
    std::uint64_t now_us() {
        const std::uint32_t c = hal_cycle_counter();
        cycles_ += static_cast<std::uint32_t>(c - last_);
        last_ = c;
        return hz_ == 0u ? 0u : cycles_ * 1000000u / hz_;
    }

private:
    std::uint32_t hz_;
    std::uint32_t last_;
    std::uint64_t cycles_ = 0u;
};

void link_send(void*, const std::uint8_t* bytes, std::size_t n) {
    (void)hal_link_write(bytes, static_cast<std::uint32_t>(n)); /* a closed link ends the loop */
}

HilSession g_session(link_send, nullptr);
std::uint8_t g_rx[64];

}  // namespace

HilReport run_hil() {
    hal_tick_start(0u); /* free-running cycle counter: the clock and Command.step_cycles */
    MicroClock clock;
    g_session.start();
    for (;;) {
        const std::uint32_t wait = g_session.wait_us(clock.now_us());
        hal_link_wait(wait == LinkWatchdog::kDisabled ? UINT32_MAX : wait);
        /* The deadline first: a measurement that comes after it does not undo the trip. */
        g_session.poll(clock.now_us());
        const std::int32_t n = hal_link_read(g_rx, sizeof g_rx);
        if (n < 0) {
            break;
        }
        if (n > 0) {
            g_session.receive(g_rx, static_cast<std::size_t>(n), clock.now_us());
        }
    }
    const HilCounters& c = g_session.counters();
    const auto& s = g_session.link_stats();
    HilReport r{};
    r.frames_ok = s.frames_ok;
    r.crc_errors = s.crc_errors;
    r.cobs_errors = s.cobs_errors;
    r.oversize = s.oversize;
    r.malformed = s.malformed + s.bad_version;
    r.measurements = c.measurements;
    r.steps = c.steps;
    r.duplicates = c.duplicates;
    r.stale = c.stale;
    r.seq_gaps = c.seq_gaps;
    r.watchdog_trips = g_session.watchdog().trips();
    r.max_step_cycles = c.max_step_cycles;
    r.faults = g_session.faults();
    safe_state(r.faults); /* the host is gone: 0 V */
    return r;
}

}  // namespace fw
