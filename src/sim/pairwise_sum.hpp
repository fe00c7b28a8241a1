// numpy's pairwise summation of float64 (np.add.reduce / np.sum / np.mean of a contiguous
// array: numpy/_core/src/umath/loops_utils.h.src, PW_BLOCKSIZE 128), computed as the values
// arrive, so that a trip's RMS needs a few leaf sums per scenario instead of every sample.
//
// numpy splits n > 128 values at n2 = n/2 - (n/2) % 8 and adds the two halves' sums; a block
// of 8 <= n <= 128 values is summed with 8 accumulators, combined as
// ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)), then the n % 8 rest is added one by one;
// fewer than 8 values are added one by one from 0. Same operations, same order, here.
#ifndef CRANE_SERVO_SIM_PAIRWISE_SUM_HPP
#define CRANE_SERVO_SIM_PAIRWISE_SUM_HPP

#include <cstddef>
#include <cstdint>

#include "crane_servo_sim.h"

namespace crane_servo_sim {

constexpr std::size_t kPairwiseBlock = 128;

// The block (leaf) of numpy's recursion that holds element j of n: its start and length.
inline void pairwise_leaf(std::size_t n, std::size_t j, std::size_t& start, std::size_t& len)
{
    start = 0;
    len = n;
    while (len > kPairwiseBlock) {
        std::size_t n2 = len / 2;
        n2 -= n2 % 8;
        if (j < start + n2) {
            len = n2;
        } else {
            start += n2;
            len -= n2;
        }
    }
}

// Number of leaves of n values.
inline std::size_t pairwise_leaves(std::size_t n)
{
    if (n <= kPairwiseBlock) return 1;
    std::size_t n2 = n / 2;
    n2 -= n2 % 8;
    return pairwise_leaves(n2) + pairwise_leaves(n - n2);
}

// The running state of one sum (crane_servo_sim.h): the current leaf's accumulators, and
// the number of finished leaves, stored in order in the caller's array.
using PairwiseState = cs_sim_sum;

// Add value v, element j of n, to the sum; leaf sums go to leaves[state.leaves++].
inline void pairwise_add(PairwiseState& s, std::size_t n, std::size_t j, double v,
                         double* leaves)
{
    if (j == 0) s.leaves = 0;
    std::size_t start, len;
    pairwise_leaf(n, j, start, len);
    const std::size_t p = j - start;
    if (len < 8) {
        if (p == 0) s.res = 0.;
        s.res += v;
    } else {
        const std::size_t body = len - (len % 8);
        if (p < 8) {
            s.r[p] = v;
        } else if (p < body) {
            s.r[p % 8] += v;
        } else {
            s.res += v;
        }
        if (p + 1 == body) {
            s.res = ((s.r[0] + s.r[1]) + (s.r[2] + s.r[3])) +
                    ((s.r[4] + s.r[5]) + (s.r[6] + s.r[7]));
        }
    }
    if (p + 1 == len) leaves[s.leaves++] = s.res;
}

// The sum of n values from their leaf sums (numpy's recursion: left half, then right half).
inline double pairwise_combine(std::size_t n, const double* leaves, std::size_t& next)
{
    if (n <= kPairwiseBlock) return leaves[next++];
    std::size_t n2 = n / 2;
    n2 -= n2 % 8;
    const double left = pairwise_combine(n2, leaves, next);  // evaluated first, as numpy
    const double right = pairwise_combine(n - n2, leaves, next);
    return left + right;
}

}  // namespace crane_servo_sim

#endif
