/*
 * The HIL mode's main loop: the HilSession (hil_session.hpp) on the board's link (hal.h
 * hal_link_*), on a microsecond clock made from hal_cycle_counter(). Waits for link bytes
 * (sleeping in poll() on POSIX, polling the UART on Cortex-M) no longer than the watchdog's
 * deadline, so that a cut link is seen on time. Pacing is the host's: the firmware steps on
 * every received measurement, in lockstep (the host waits for each command; QEMU -icount
 * works) and in real time (the host sends one per Ts; the watchdog holds it to 1.5 Ts).
 * Returns when the link closes (the host hung up).
 */
#ifndef CRANE_SERVO_FW_HIL_LOOP_HPP
#define CRANE_SERVO_FW_HIL_LOOP_HPP

#include <cstdint>

namespace fw {

struct HilReport {
    std::uint32_t frames_ok, crc_errors, cobs_errors, oversize, malformed;
    std::uint32_t measurements, steps, duplicates, stale, seq_gaps, watchdog_trips;
    std::uint32_t max_step_cycles;
    std::uint32_t faults; /* latched at the end */
};

/* hal_link_open() must have succeeded. */
HilReport run_hil();

}  // namespace fw

#endif
