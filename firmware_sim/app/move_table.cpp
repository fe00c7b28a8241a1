#include "move_table.hpp"

#include "live_config.h"

namespace fw {

/* Trip 1: x 0.05 -> 0.50 m, l 0.25 -> 0.05 m hoisted in the accelerating zone; trip 2: back,
 * lowered in the decelerating zone; trips 3, 4 repeat them (docs/paper_readings.md). */
const TableMove kPaperTrips[4] = {
    {{0.50f, 0.05f, 0u}, CRANE_SERVO_FW_DWELL_TICKS},
    {{0.05f, 0.25f, 1u}, CRANE_SERVO_FW_DWELL_TICKS},
    {{0.50f, 0.05f, 0u}, CRANE_SERVO_FW_DWELL_TICKS},
    {{0.05f, 0.25f, 1u}, CRANE_SERVO_FW_DWELL_TICKS},
};

bool MoveTable::next_move(void* context, std::uint32_t tick, MoveCommand* move) {
    MoveTable& t = *static_cast<MoveTable*>(context);
    if (t.next_ >= t.count_) {
        return false;
    }
    /* Asked while idle: the first ask after a move is the tick it was found done. */
    if (t.next_ > 0u) {
        if (!t.waiting_) {
            t.waiting_ = true;
            t.idle_since_ = tick;
        }
        if (tick - t.idle_since_ < t.moves_[t.next_ - 1u].dwell_ticks) {
            return false;
        }
    }
    *move = t.moves_[t.next_++].move;
    t.waiting_ = false;
    return true;
}

}  // namespace fw
