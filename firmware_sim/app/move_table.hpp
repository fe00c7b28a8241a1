/*
 * A fixed list of moves as a CommandSource: each move starts when the previous one is done
 * and its dwell is over; after the last one the controller holds. kPaperTrips is the default
 * table: the paper's four trips (docs/paper_readings.md).
 */
#ifndef CRANE_SERVO_FW_MOVE_TABLE_HPP
#define CRANE_SERVO_FW_MOVE_TABLE_HPP

#include <cstdint>

#include "live_loop.hpp"

namespace fw {

struct TableMove {
    MoveCommand move;
    std::uint32_t dwell_ticks; /* wait after this move is done, before the next one */
};

extern const TableMove kPaperTrips[4];

class MoveTable {
public:
    constexpr MoveTable(const TableMove* moves, std::uint32_t count) : moves_(moves), count_(count) {}
    CommandSource source() { return CommandSource{&MoveTable::next_move, this}; }

private:
    static bool next_move(void* context, std::uint32_t tick, MoveCommand* move);

    const TableMove* moves_;
    std::uint32_t count_;
    std::uint32_t next_ = 0u;
    bool waiting_ = false;     /* the previous move is done; its dwell is being counted */
    std::uint32_t idle_since_ = 0u;
};

}  // namespace fw

#endif
