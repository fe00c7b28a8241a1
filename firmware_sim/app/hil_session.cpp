/* The HIL mode's protocol engine (see hil_session.hpp). */
#include "hil_session.hpp"

#include "crane_servo/wire/config_hash.hpp"
#include "crane_servo_gains.h"
#include "hal.h"
#include "live_config.h"
#include "live_loop.hpp"

/* The resolutions the controller port converts counts with; the hello reply tells the host. */
#include "encoder_defaults.h"

namespace fw {
namespace {

namespace wire = crane_servo::wire;

/* The configuration the image was built from, hashed at compile time (config_hash.hpp). */
constexpr std::uint64_t kConfigHash = wire::config_hash(crane_servo_gains_d);

#if defined(CRANE_SERVO_FW_SCALAR_FIXED)
constexpr wire::Scalar kWireScalar = wire::Scalar::kFixed;
#elif defined(CRANE_SERVO_FW_SCALAR_DOUBLE)
constexpr wire::Scalar kWireScalar = wire::Scalar::kDouble;
#else
constexpr wire::Scalar kWireScalar = wire::Scalar::kFloat;
#endif

constexpr std::uint8_t kStatusNotReady = 4u; /* CS_ERR_NOT_READY */
constexpr std::uint8_t kStatusMove = 6u;     /* CS_ERR_MOVE: a value is not finite */
constexpr std::uint8_t kStatusFault = 7u;    /* CS_FAULT */

bool finite(float v) { return __builtin_isfinite(v); }

}  // namespace

void HilSession::start() {
    const std::uint8_t delimiter = wire::kDelimiter;
    send_(context_, &delimiter, 1u);
}

void HilSession::receive(const std::uint8_t* bytes, std::size_t n, std::uint64_t now_us) {
    wire::Message m;
    for (std::size_t i = 0; i < n; ++i) {
        if (reader_.push(bytes[i], &m)) {
            handle(m, now_us);
        }
    }
}

void HilSession::poll(std::uint64_t now_us) {
    if (watchdog_.check(now_us)) {
        faults_ |= wire::kFaultLinkWatchdog;
        safe_state(faults_);
        telemetry(wire::kTelemetryFault, false);
    }
}

void HilSession::handle(const wire::Message& m, std::uint64_t now_us) {
    using T = wire::MsgType;
    if (m.type == T::kHelloRequest) {
        order_.restart(); /* a (new) host: its numbering starts here */
        hello();
        return;
    }
    /* A board-to-host type coming in (an echo, a loop-back): not a request, ignored. */
    if (m.type != T::kReset && m.type != T::kStartMove && m.type != T::kMeasurement &&
        m.type != T::kTelemetryRequest) {
        return;
    }
    const bool is_measurement = m.type == T::kMeasurement;
    /* The host numbers all its frames in one sequence; a gap is counted on new measurements,
     * and not on the first one after a Reset (which restarts the check). */
    const bool gap = order_.have() && check_gap_ &&
                     m.seq != static_cast<std::uint16_t>(order_.newest() + 1u);
    const SeqOrder::Verdict verdict = order_.take(m.seq);
    if (verdict == SeqOrder::Verdict::kRepeat && m.type == last_type_) {
        if (is_measurement) {
            ++counters_.duplicates;
            ++counters_.measurements;
            watchdog_.feed(now_us); /* the host is alive: it retransmits its sample */
        }
        if (last_reply_len_ != 0u) {
            send_(context_, last_reply_, last_reply_len_);
        }
        return;
    }
    if (verdict != SeqOrder::Verdict::kNew) { /* older, or the newest number on another type */
        stale(m);
        return;
    }
    if (is_measurement && gap) {
        ++counters_.seq_gaps;
    }
    check_gap_ = true;
    last_type_ = m.type;
    last_reply_len_ = 0u;
    switch (m.type) {
        case T::kReset: reset(m); break;
        case T::kStartMove: start_move(m); break;
        case T::kMeasurement: measurement(m, now_us); break;
        case T::kTelemetryRequest: telemetry(wire::kTelemetryRequested, true); break;
        default: break;
    }
}

void HilSession::hello() {
    wire::Message r{};
    r.type = wire::MsgType::kHelloReply;
    wire::HelloReply& h = r.body.hello_reply;
    h.protocol_version = wire::kProtocolVersion;
    h.scalar = static_cast<std::uint8_t>(kWireScalar);
    h.capabilities = wire::kCapRealTime | (hal_cycle_hz() != 0u ? wire::kCapStepCycles : 0u);
    h.ts_us = sample_time_us();
    h.cycle_hz = hal_cycle_hz();
    h.config_hash = kConfigHash;
    h.resolution[0] = static_cast<float>(CRANE_SERVO_GAINS_ENCODER_X_M_PER_COUNT);
    h.resolution[1] = static_cast<float>(CRANE_SERVO_GAINS_ENCODER_L_M_PER_COUNT);
    h.resolution[2] = static_cast<float>(CRANE_SERVO_GAINS_ENCODER_THETA_RAD_PER_COUNT);
    const char* board = hal_board_name();
    for (std::size_t i = 0; i < sizeof h.board; ++i) {
        h.board[i] = *board != '\0' ? *board++ : '\0';
    }
    send(r, false);
}

void HilSession::ack(const wire::Message& m, std::uint8_t status) {
    wire::Message r{};
    r.type = wire::MsgType::kAck;
    r.body.ack.acked_type = static_cast<std::uint8_t>(m.type);
    r.body.ack.status = status;
    r.body.ack.acked_seq = m.seq;
    r.body.ack.faults = faults_;
    send(r, true);
}

void HilSession::reset(const wire::Message& m) {
    const wire::Reset& b = m.body.reset;
    if (b.pacing > static_cast<std::uint8_t>(wire::Pacing::kRealTime)) {
        ack(m, wire::kAckBadArgument);
        return;
    }
    /* A value the scalar cannot hold (NaN, inf, outside the format) is refused, not clamped. */
    Position x0;
    Position l0;
    if (!finite(b.x0) || !finite(b.l0) || !position_from_float(b.x0, x0) ||
        !position_from_float(b.l0, l0)) {
        ack(m, kStatusMove);
        return;
    }
    const int s = fw::reset(x0, l0);
    if (s != 0) {
        ack(m, static_cast<std::uint8_t>(s)); /* the previous state (and latch) stays */
        return;
    }
    x0_ = x0;
    l0_ = l0;
    counters_.steps = 0u; /* "steps since the last Reset" */
    check_gap_ = false;
    pacing_ = static_cast<wire::Pacing>(b.pacing);
    reset_ok_ = true;
    faults_ = 0u;
    watchdog_.arm(b.watchdog_us == 0u ? LinkWatchdog::default_timeout_us(sample_time_us())
                                      : b.watchdog_us);
    safe_state(0u); /* 0 V until the first step, fault line cleared */
    ack(m, 0u);
}

void HilSession::start_move(const wire::Message& m) {
    const wire::StartMove& b = m.body.start_move;
    if (!reset_ok_) {
        ++counters_.no_reset;
        ack(m, kStatusNotReady);
    } else if ((faults_ & wire::kFaultLinkWatchdog) != 0u) {
        ack(m, wire::kAckLinkFault);
    } else if (b.hoist_zone > 1u) {
        ack(m, wire::kAckBadArgument);
    } else {
        Position x_target;
        Position l_target;
        if (!finite(b.x_target) || !finite(b.l_target) ||
            !position_from_float(b.x_target, x_target) ||
            !position_from_float(b.l_target, l_target)) {
            ack(m, kStatusMove);
        } else {
            ack(m, static_cast<std::uint8_t>(fw::start_move(x_target, l_target, b.hoist_zone)));
        }
    }
}

void HilSession::measurement(const wire::Message& m, std::uint64_t now_us) {
    ++counters_.measurements;
    wire::Message r{};
    r.type = wire::MsgType::kCommand;
    wire::Command& c = r.body.command;
    c.echo_seq = m.seq;
    if (!reset_ok_) {
        ++counters_.no_reset;
        c.status = kStatusNotReady;
        send(r, true);
        return;
    }
    watchdog_.feed(now_us);
    if ((faults_ & wire::kFaultLinkWatchdog) != 0u) {
        /* Latched until a Reset: no step, 0 V (already on the motors since the trip). */
        c.status = kStatusFault;
        c.faults = faults_;
        send(r, true);
        return;
    }
    const std::int32_t* k = m.body.measurement.counts;
    const Position y_x = position_from_counts(k[0], 0) + x0_;
    const Position y_l = position_from_counts(k[1], 1) + l0_;
    const Angle y_theta = angle_from_counts(k[2]);
    Voltage u[2];
    /* Only the controller step is timed (the budget's contract). */
    const std::uint32_t t0 = hal_cycle_counter();
    const int s = step(y_x, y_l, y_theta, u);
    const std::uint32_t cycles = hal_cycle_counter() - t0;
    const StepInfo info = last_step_info();
    ++counters_.steps;
    if (cycles > counters_.max_step_cycles) {
        counters_.max_step_cycles = cycles;
    }
    const bool latched_now = s == kStatusFault && (faults_ & FW_FAULT_CONTROLLER) == 0u;
    if (latched_now) {
        faults_ |= FW_FAULT_CONTROLLER | info.faults;
        safe_state(faults_);
    }
    c.u[0] = to_float(u[0]);
    c.u[1] = to_float(u[1]);
    hal_write_voltages(c.u);
    c.faults = info.faults | faults_;
    c.step_cycles = cycles;
    c.flags = info.flags;
    c.status = static_cast<std::uint8_t>(s);
    c.phase = info.phase;
    send(r, true);
    if (latched_now) {
        /* A fault latched: one unasked Telemetry; the cached reply stays the Command, so that
         * a retransmitted measurement still gets its Command. */
        telemetry(wire::kTelemetryFault, false);
    }
}

void HilSession::stale(const wire::Message& m) {
    using T = wire::MsgType;
    if (m.type == T::kTelemetryRequest) {
        telemetry(wire::kTelemetryRequested, false); /* reads nothing old: answered as asked */
        return;
    }
    wire::Message r{};
    if (m.type == T::kMeasurement) {
        /* Not a step and not the watchdog's food: a replay cannot keep a dead link alive. */
        ++counters_.measurements;
        ++counters_.stale;
        r.type = T::kCommand;
        r.body.command.echo_seq = m.seq;
        r.body.command.status = kStatusStale;
        r.body.command.faults = faults_;
    } else {
        r.type = T::kAck;
        r.body.ack.acked_type = static_cast<std::uint8_t>(m.type);
        r.body.ack.status = kStatusStale;
        r.body.ack.acked_seq = m.seq;
        r.body.ack.faults = faults_;
    }
    send(r, false); /* the reply cache stays the newest frame's */
}

void HilSession::telemetry(std::uint8_t reason, bool cache) {
    wire::Message r{};
    r.type = wire::MsgType::kTelemetry;
    wire::Telemetry& t = r.body.telemetry;
    t.reason = reason;
    t.faults = faults_;
    t.link = reader_.stats().counters();
    t.seq_gaps = counters_.seq_gaps;
    t.duplicates = counters_.duplicates + counters_.stale; /* answered without a step */
    t.watchdog_trips = watchdog_.trips();
    t.steps = counters_.steps;
    t.max_step_cycles = counters_.max_step_cycles;
    send(r, cache);
}

void HilSession::send(wire::Message& m, bool cache) {
    std::uint8_t buf[wire::kMaxEncodedFrame];
    const std::size_t n = writer_.write(m, buf, sizeof buf);
    send_(context_, buf, n);
    if (cache) {
        for (std::size_t i = 0; i < n; ++i) {
            last_reply_[i] = buf[i];
        }
        last_reply_len_ = n;
    }
}

}  // namespace fw
