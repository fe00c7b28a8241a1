/*
 * Which host frames are new (issue 24): the HIL session acts once per new sequence number and
 * answers a repeated or older one without acting (docs/serial_protocol.md, "Sequence
 * numbers"), so that a delayed, duplicated, reordered or replayed measurement never steps the
 * controller.
 *
 * Sequence numbers are 16 bits and wrap, so "newer" is serial number arithmetic (RFC 1982):
 * seq is newer than the newest seen when (seq - newest) mod 2^16 is in [1, 2^15). A frame
 * late by 2^15 frames or more (5.5 min at Ts = 10 ms) would pass for new: no link holds a
 * frame that long.
 *
 * Pure logic, tested on the host (firmware_sim/tests/test_seq_order.cpp).
 */
#ifndef CRANE_SERVO_FW_SEQ_ORDER_HPP
#define CRANE_SERVO_FW_SEQ_ORDER_HPP

#include <cstdint>

namespace fw {

/* Command.status / Ack.status of a frame older than the newest one: answered, not acted on
 * (beyond the cs_status codes and kAck* of crane_servo/wire/messages.hpp). */
inline constexpr std::uint8_t kStatusStale = 0x43u;

/* seq is newer than `than` in 16-bit serial number arithmetic. */
constexpr bool seq_newer(std::uint16_t seq, std::uint16_t than) {
    const std::uint16_t d = static_cast<std::uint16_t>(seq - than);
    return d != 0u && d < 0x8000u;
}

class SeqOrder {
public:
    enum class Verdict : std::uint8_t {
        kNew,    /* newer than every frame so far (or the first): act on it */
        kRepeat, /* the newest frame's number again: a retransmission, answer it again */
        kStale,  /* older than the newest: delayed, reordered or replayed, do not act */
    };

    /* A new host (a Hello): its numbering starts with its next frame. */
    void restart() { have_ = false; }

    /* Classifies seq; a new one becomes the newest. */
    Verdict take(std::uint16_t seq) {
        if (!have_ || seq_newer(seq, newest_)) {
            have_ = true;
            newest_ = seq;
            return Verdict::kNew;
        }
        return seq == newest_ ? Verdict::kRepeat : Verdict::kStale;
    }

    bool have() const { return have_; }
    std::uint16_t newest() const { return newest_; }

private:
    std::uint16_t newest_ = 0u;
    bool have_ = false;
};

}  // namespace fw

#endif
