/*
 * Which host frames are new (app/seq_order.hpp): 16-bit serial number arithmetic, through the
 * wrap at 65535 -> 0 (a real-time run at Ts = 10 ms wraps every 11 minutes).
 */
#include <cstdio>

#include "seq_order.hpp"

namespace {

int g_failures = 0;

void expect(bool ok, const char* what) {
    if (!ok) {
        std::printf("FAIL: %s\n", what);
        ++g_failures;
    }
}

using V = fw::SeqOrder::Verdict;

}  // namespace

int main() {
    static_assert(fw::seq_newer(1u, 0u) && !fw::seq_newer(0u, 1u), "1 after 0");
    static_assert(fw::seq_newer(0u, 0xFFFFu), "0 follows 65535 (the wrap)");
    static_assert(!fw::seq_newer(0xFFFFu, 0u), "65535 is before 0 after the wrap");
    static_assert(!fw::seq_newer(7u, 7u), "a number is not newer than itself");
    static_assert(fw::seq_newer(0x7FFFu, 0u) && !fw::seq_newer(0x8000u, 0u),
                  "newer: up to 2^15 - 1 ahead");

    /* A run through the wrap: every next number is new, its repeat a repeat, every number
     * up to 1000 behind stale, on both sides of the wrap. */
    fw::SeqOrder order;
    expect(order.take(65000u) == V::kNew, "the first frame is new, whatever its number");
    std::uint16_t seq = 65000u;
    int wrong = 0;
    for (int k = 0; k < 3000; ++k) {
        seq = static_cast<std::uint16_t>(seq + 1u);
        wrong += order.take(seq) != V::kNew;
        wrong += order.take(seq) != V::kRepeat;
        for (std::uint16_t back = 1u; back <= 1000u && back <= k + 1; back += 37u) {
            wrong += order.take(static_cast<std::uint16_t>(seq - back)) != V::kStale;
        }
        wrong += order.newest() != seq; /* a stale or repeated frame leaves the newest */
    }
    expect(wrong == 0, "new, repeat, stale through 65535 -> 0");
    expect(seq == static_cast<std::uint16_t>(65000u + 3000u) && seq < 65000u, "the run wrapped");
    expect(order.take(65535u) == V::kStale, "a frame from before the wrap is stale after it");

    /* A skip ahead (frames lost) is new; then the skipped numbers are stale. */
    expect(order.take(static_cast<std::uint16_t>(seq + 5u)) == V::kNew, "a gap ahead is new");
    expect(order.take(static_cast<std::uint16_t>(seq + 3u)) == V::kStale, "skipped: stale");

    /* A new host: its numbering starts again. */
    order.restart();
    expect(!order.have() && order.take(0u) == V::kNew && order.take(1u) == V::kNew,
           "after restart, 0 and 1 are new");

    if (g_failures == 0) {
        std::printf("seq order: ok\n");
    }
    return g_failures == 0 ? 0 : 1;
}
