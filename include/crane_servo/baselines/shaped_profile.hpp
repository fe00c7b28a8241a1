// The shaped travel acceleration of one move, sample by sample (the zv / zvd baselines).
//
// The paper's LSPB is planned over n_final minus the shaper's span (so the shaped move still
// ends at t_f; a profile that does not fit keeps the speed limit and raises the acceleration)
// and spread by a ZV or ZVD shaper (input_shaper.hpp): one shaper for the rope length at the
// trip's start, or, following the rope, each sample's acceleration spread with the shaper of
// the hoist reference's rope length at that sample. The weights sum to 1 at every sample, so
// the velocity still ends at 0; the rope-following profile is scaled so that the forward-
// Euler reference lands exactly on the distance (a pre-pass at plan time). Same rules as
// python/crane_servo/controller/baselines/shaping.py. No heap: a ring of kMaxSpan + 1 values
// holds the impulses still to come. IEEE scalars only.
#ifndef CRANE_SERVO_BASELINES_SHAPED_PROFILE_HPP
#define CRANE_SERVO_BASELINES_SHAPED_PROFILE_HPP

#include <cmath>
#include <cstdint>

#include "crane_servo/baselines/input_shaper.hpp"

namespace crane_servo {
namespace baselines {

// N_b samples of +accel, N_c of 0, N_b of -accel (the paper's sample-exact LSPB).
template <typename S>
struct LspbSteps {
    std::int64_t n_blend{1};
    std::int64_t n_cruise{0};
    S accel{0};

    std::int64_t total() const { return 2 * n_blend + n_cruise; }
    S acceleration(std::int64_t j) const
    {
        if (j >= 0 && j < n_blend) return accel;
        const std::int64_t d = n_blend + n_cruise;
        if (j >= d && j < d + n_blend) return -accel;
        return S(0);
    }
};

namespace detail {

// ceil with the planner's relative tolerance 1e-9 (twin.ceil_tol)
template <typename S>
std::int64_t ceil_tol(S value)
{
    const S nearest = std::round(value);
    if (std::fabs(value - nearest) <= S(1e-9) * std::fabs(value)) {
        return static_cast<std::int64_t>(nearest);
    }
    return static_cast<std::int64_t>(std::ceil(value));
}

}  // namespace detail

// The paper's plan (twin.plan_lspb); inputs must be finite, limits and ts > 0.
template <typename S>
LspbSteps<S> plan_lspb(S distance, S accel_max, S speed_max, S ts)
{
    const S dist = std::fabs(distance);
    LspbSteps<S> p{};
    std::int64_t nb = detail::ceil_tol(speed_max / (accel_max * ts));
    nb = nb > 1 ? nb : 1;
    const std::int64_t n_total = detail::ceil_tol(dist / (speed_max * ts));
    const std::int64_t nc = n_total - nb > 0 ? n_total - nb : 0;
    if (nc == 0) {
        nb = detail::ceil_tol(std::sqrt(dist / (accel_max * ts * ts)));
        nb = nb > 1 ? nb : 1;
    }
    p.n_blend = nb;
    p.n_cruise = nc;
    p.accel = distance == S(0) ? S(0) : distance / (S(nb) * S(nb + nc) * ts * ts);
    return p;
}

// The plan, or one of at most n_max samples (shaping.fit_lspb); false if n_max < 2.
template <typename S>
bool fit_lspb(S distance, S accel_max, S speed_max, S ts, std::int64_t n_max, LspbSteps<S>& out)
{
    const LspbSteps<S> plan = plan_lspb(distance, accel_max, speed_max, ts);
    if (plan.total() <= n_max) {
        out = plan;
        return true;
    }
    if (n_max < 2) return false;
    std::int64_t n_sum = detail::ceil_tol(std::fabs(distance) / (speed_max * ts));
    n_sum = n_sum > 1 ? n_sum : 1;  // N_b + N_c at the speed limit
    LspbSteps<S> p{};
    if (n_sum < n_max && n_max <= 2 * n_sum) {
        p.n_blend = n_max - n_sum;
        p.n_cruise = 2 * n_sum - n_max;
    } else {
        p.n_blend = n_max / 2;
        p.n_cruise = n_max % 2;
    }
    p.accel = distance == S(0) ? S(0)
                               : distance / (S(p.n_blend) * S(p.n_blend + p.n_cruise) * ts * ts);
    out = p;
    return true;
}

// The hoist reference of the move: rope length l0 at its start, its LSPB from sample start.
template <typename S>
struct HoistSchedule {
    S l0{0};
    LspbSteps<S> plan{};
    std::int64_t start{0};
};

template <typename S, int kMaxSpan = 256>
class ShapedTravelProfile {
public:
    struct Settings {
        ShaperKind kind{ShaperKind::kZv};
        bool follow_rope{false};
        S accel_max{0};
        S speed_max{0};
        S gravity{0};
        S ts{0};
        std::int64_t n_final{0};
    };

    // Plan a move of `distance`; false (nothing changes) if a shaper is refused, its span
    // exceeds kMaxSpan or leaves no room for the profile.
    bool plan(const Settings& s, S distance, const HoistSchedule<S>& hoist)
    {
        Rope rope{hoist, s.ts};
        std::int32_t span = 0;
        Shaper<S> fixed{};
        if (!s.follow_rope) {
            if (!design_shaper(s.kind, hoist.l0, s.gravity, s.ts, fixed)) return false;
            span = fixed.span();
        } else {
            for (std::int64_t k = 0; k < s.n_final; ++k, rope.advance()) {
                if (!(rope.l > S(0))) return false;
                const std::int32_t sk = shaper_span(s.kind, std::sqrt(s.gravity / rope.l), s.ts);
                if (sk < 0) return false;
                span = sk > span ? sk : span;
            }
        }
        if (span > kMaxSpan) return false;
        LspbSteps<S> input{};
        if (!fit_lspb(distance, s.accel_max, s.speed_max, s.ts, s.n_final - span, input)) {
            return false;
        }
        S scale = S(1);
        if (s.follow_rope) {
            // x(N) = Ts^2 sum_j (N-1-j) a_s(j): the reach of the unscaled profile
            S reach = S(0);
            Rope r{hoist, s.ts};
            for (std::int64_t k = 0; k < s.n_final - span; ++k, r.advance()) {
                const S a = input.acceleration(k);
                if (a == S(0)) continue;
                Shaper<S> sh{};
                if (!design_shaper(s.kind, r.l, s.gravity, s.ts, sh)) return false;
                for (int i = 0; i < sh.count; ++i) {
                    reach += sh.weight[i] * a * S(s.n_final - 1 - k - sh.delay[i]);
                }
            }
            reach *= s.ts * s.ts;
            if (reach != S(0)) scale = distance / reach;
        }
        settings_ = s;
        input_ = input;
        n_input_ = s.n_final - span;
        shaper_ = fixed;
        scale_ = scale;
        rope_ = Rope{hoist, s.ts};
        j_ = 0;
        head_ = 0;
        for (S& v : ring_) v = S(0);
        return true;
    }

    // The shaped acceleration of the next sample (0 once the move's profile is over).
    S next()
    {
        const std::int64_t j = j_;
        if (j < n_input_) {
            const S a = input_.acceleration(j);
            if (a != S(0)) {
                Shaper<S> sh = shaper_;
                if (settings_.follow_rope &&
                    !design_shaper(settings_.kind, rope_.l, settings_.gravity, settings_.ts, sh)) {
                    sh = Shaper<S>{};  // refused at plan time already; keeps next() total
                }
                for (int i = 0; i < sh.count; ++i) {
                    // delay <= kMaxSpan < kRing: one wrap at most (no 64-bit modulo on target)
                    std::int32_t slot = head_ + sh.delay[i];
                    if (slot >= kRing) slot -= kRing;
                    ring_[slot] += scale_ * sh.weight[i] * a;
                }
            }
        }
        S& slot = ring_[head_];
        const S out = slot;
        slot = S(0);
        head_ = head_ + 1 == kRing ? 0 : head_ + 1;
        rope_.advance();
        ++j_;
        return out;
    }

private:
    static constexpr int kRing = kMaxSpan + 1;

    // The hoist reference's rope length, advanced as the reference model does (eq 14).
    struct Rope {
        HoistSchedule<S> h{};
        S ts{0};
        S l{0};
        S v{0};
        std::int64_t k{0};
        Rope() = default;
        Rope(const HoistSchedule<S>& hs, S t) : h(hs), ts(t), l(hs.l0) {}
        void advance()
        {
            const S a = h.plan.acceleration(k - h.start);
            l = l + ts * v;
            v = v + ts * a;
            ++k;
        }
    };

    Settings settings_{};
    LspbSteps<S> input_{};
    std::int64_t n_input_{0};
    Shaper<S> shaper_{};
    S scale_{1};
    Rope rope_{};
    std::int64_t j_{0};
    std::int32_t head_{0};  // ring slot of sample j_
    S ring_[kRing]{};
};

}  // namespace baselines
}  // namespace crane_servo

#endif  // CRANE_SERVO_BASELINES_SHAPED_PROFILE_HPP
