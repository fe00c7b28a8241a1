/*
 * The HIL mode's protocol engine (issue 8, docs/serial_protocol.md): bytes in from the link,
 * frames out, the controller stepped once per measurement. Frames are parsed by the wire
 * FrameReader (include/crane_servo/wire/): only a frame that passes every check (COBS, CRC-32C,
 * version, type, length, reserved bytes) is handled, so a corrupt frame never reaches the
 * controller.
 *
 *   Hello     -> HelloReply (version, scalar, capabilities, Ts, cycle_hz, config hash,
 *                encoder resolutions, board)
 *   Reset     -> controller reset(x0, l0), the link fault cleared, the watchdog armed with
 *                watchdog_us (0: 1.5 Ts); Ack with the status
 *   StartMove -> start_move; Ack with the status (kAckLinkFault while the link fault holds)
 *   Measurement -> counts to metres/radians (x0/l0 of the Reset + counts x resolution), one
 *                step (only the step is timed: Command.step_cycles), the voltages to the
 *                motors (hal_write_voltages), Command echoing the measurement's seq
 *   TelemetryRequest -> Telemetry
 * Only a frame with a new sequence number is acted on (seq_order.hpp, 16-bit wrap): the newest
 * frame's number again (same type) is a retransmission, its reply is sent again; an older
 * number (a delayed, reordered or replayed frame) is answered with status kStatusStale and
 * nothing is done: a Command with 0 V that is not a step, an Ack of a Reset or StartMove not
 * executed. So the controller steps once per new measurement, never on a stale one. A Hello
 * starts the numbering afresh. A fault that latches (the link watchdog, the controller's
 * measurement check) sends one unasked Telemetry (reason kTelemetryFault).
 *
 * The link watchdog (link_watchdog.hpp): no valid measurement within the timeout -> 0 V,
 * the latched fault kFaultLinkWatchdog, an unsolicited Telemetry (reason kTelemetryFault);
 * measurements are then answered with 0 V and the fault until a Reset.
 *
 * Time is the caller's (a microsecond clock), output goes through a callback: the engine is
 * tested on the host without a link (firmware_sim/tests/test_hil_session.cpp).
 */
#ifndef CRANE_SERVO_FW_HIL_SESSION_HPP
#define CRANE_SERVO_FW_HIL_SESSION_HPP

#include <cstddef>
#include <cstdint>

#include "controller_port.hpp"
#include "crane_servo/wire/frame_reader.hpp"
#include "crane_servo/wire/frame_writer.hpp"
#include "crane_servo/wire/messages.hpp"
#include "link_watchdog.hpp"
#include "seq_order.hpp"

namespace fw {

/* Sends n encoded bytes on the link. */
using LinkSend = void (*)(void* context, const std::uint8_t* bytes, std::size_t n);

struct HilCounters {
    std::uint32_t measurements;  /* valid Measurement frames (repeats and stale ones included) */
    std::uint32_t steps;         /* controller steps since the last Reset */
    std::uint32_t duplicates;    /* retransmitted measurements answered from the reply cache */
    std::uint32_t stale;         /* measurements older than the newest frame: not stepped */
    std::uint32_t seq_gaps;      /* a new measurement's seq other than the newest frame's + 1 */
    std::uint32_t no_reset;      /* measurements / moves before any accepted Reset */
    std::uint32_t max_step_cycles;
};

class HilSession {
public:
    HilSession(LinkSend send, void* context) : send_(send), context_(context) {}

    /* Opens the session: one delimiter, closing any half frame the host holds. */
    void start();
    /* Bytes received at now_us. */
    void receive(const std::uint8_t* bytes, std::size_t n, std::uint64_t now_us);
    /* The watchdog at now_us: trips (0 V, latched fault, Telemetry) when it is due. */
    void poll(std::uint64_t now_us);
    /* How long the caller may wait for bytes before poll() is due [us];
     * LinkWatchdog::kDisabled = no deadline. */
    std::uint32_t wait_us(std::uint64_t now_us) const { return watchdog_.time_left_us(now_us); }

    std::uint32_t faults() const { return faults_; }
    const HilCounters& counters() const { return counters_; }
    const crane_servo::wire::FrameReader::Stats& link_stats() const { return reader_.stats(); }
    const LinkWatchdog& watchdog() const { return watchdog_; }
    bool realtime() const { return pacing_ == crane_servo::wire::Pacing::kRealTime; }

private:
    void handle(const crane_servo::wire::Message& m, std::uint64_t now_us);
    void hello();
    void reset(const crane_servo::wire::Message& m);
    void start_move(const crane_servo::wire::Message& m);
    void measurement(const crane_servo::wire::Message& m, std::uint64_t now_us);
    /* A frame older than the newest: answered with kStatusStale, not acted on. */
    void stale(const crane_servo::wire::Message& m);
    void telemetry(std::uint8_t reason, bool cache);
    void ack(const crane_servo::wire::Message& m, std::uint8_t status);
    /* Encodes, sends and (cache) keeps the bytes as the reply to the frame being handled. */
    void send(crane_servo::wire::Message& m, bool cache);

    LinkSend send_;
    void* context_;
    crane_servo::wire::FrameReader reader_;
    crane_servo::wire::FrameWriter writer_;
    LinkWatchdog watchdog_;
    HilCounters counters_{};
    Position x0_{};
    Position l0_{};
    std::uint32_t faults_ = 0u; /* latched firmware-level faults (FW_FAULT_*, kFaultLink*) */
    crane_servo::wire::Pacing pacing_ = crane_servo::wire::Pacing::kLockstep;
    bool reset_ok_ = false;
    bool check_gap_ = false; /* false: the next measurement's seq is not checked (a Reset) */
    /* The newest host frame (its number, its type) and the reply it got (retransmissions). */
    SeqOrder order_;
    crane_servo::wire::MsgType last_type_ = crane_servo::wire::MsgType::kHelloRequest;
    std::uint8_t last_reply_[crane_servo::wire::kMaxEncodedFrame] = {};
    std::size_t last_reply_len_ = 0u;
};

}  // namespace fw

#endif
