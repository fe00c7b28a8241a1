// Discrete LQR of the trolley on the linearised travel + swing model (the lqr baseline).
//
// State [x, v_x, theta, omega]; a gain table designed offline (python/crane_servo/controller/
// baselines/lqr.py, design_lqr): per rope length the ZOH model (A, B), the LQR gain K and the
// predictor observer gain L (measurements x and theta), interpolated linearly in the measured
// rope length. One step:
//   u_ff = phi v_r + gamma a_r + lambda f_c   (the paper's feedforward, eq 19, f_c = Coulomb
//                                              friction at the reference speed, eq 17)
//   u    = sat(u_ff + K [x_r - x_hat, v_r - v_hat, -theta_hat, -omega_hat])
//   x_hat := A x_hat + B (u - lambda f_c) + L ([y_x, y_theta] - [x_hat, theta_hat])
// Fixed-size Eigen, no heap. IEEE scalars only.
#ifndef CRANE_SERVO_BASELINES_LQR_TRAVEL_HPP
#define CRANE_SERVO_BASELINES_LQR_TRAVEL_HPP

#include <Eigen/Core>
#include <type_traits>

namespace crane_servo {
namespace baselines {

template <typename S, int kMaxLengths = 16>
struct LqrTable {
    static_assert(kMaxLengths >= 2, "a table needs two lengths to interpolate");
    int count{0};                        // lengths used, 2..kMaxLengths, increasing
    S length[kMaxLengths]{};             // [m]
    Eigen::Matrix<S, 4, 4> a[kMaxLengths];
    Eigen::Matrix<S, 4, 1> b[kMaxLengths];
    Eigen::Matrix<S, 1, 4> k[kMaxLengths];
    Eigen::Matrix<S, 4, 2> l[kMaxLengths];
};

// Constants of the travel axis for the feedforward and the friction model.
template <typename S>
struct TravelConstants {
    S phi{0};
    S gamma{0};
    S lambda{0};
    S alpha1{0};
    S alpha2{0};
    S u_max{0};
    S ts{0};
    S deadband{S(1e-6)};  // reference speeds within it count as rest (twin.FRICTION_DEADBAND)
};

template <typename S, int kMaxLengths = 16>
class LqrTravel {
    static_assert(std::is_floating_point<S>::value, "baselines run in float or double");

public:
    using Table = LqrTable<S, kMaxLengths>;
    using Vec4 = Eigen::Matrix<S, 4, 1>;

    // false if the table is not usable (fewer than 2 lengths, more than kMaxLengths, or
    // lengths not increasing)
    bool configure(const Table& table, const TravelConstants<S>& c)
    {
        if (table.count < 2 || table.count > kMaxLengths) return false;
        for (int i = 1; i < table.count; ++i) {
            if (!(table.length[i] > table.length[i - 1])) return false;
        }
        table_ = table;
        c_ = c;
        return true;
    }

    void reset(S x0) { x_ << x0, S(0), S(0), S(0); }

    struct Output {
        S u_ff;
        S u_fb;
        S u_raw;
        S u;
        S friction;
    };

    // One step on the reference (x_r, v_r, a_r) and the measurements.
    Output step(S x_r, S v_r, S a_r, S y_x, S y_l, S y_theta)
    {
        interpolate(y_l);
        const S v_next = v_r + c_.ts * a_r;
        const S f = v_next > c_.deadband ? c_.alpha1 : (v_next < -c_.deadband ? -c_.alpha2 : S(0));
        Output o{};
        o.friction = f;
        o.u_ff = c_.phi * v_r + c_.gamma * a_r + c_.lambda * f;
        Vec4 e;
        e << x_r - x_(0), v_r - x_(1), -x_(2), -x_(3);
        o.u_fb = (k_ * e)(0);
        o.u_raw = o.u_ff + o.u_fb;
        o.u = o.u_raw > c_.u_max ? c_.u_max : (o.u_raw < -c_.u_max ? -c_.u_max : o.u_raw);
        Eigen::Matrix<S, 2, 1> innovation;
        innovation << y_x - x_(0), y_theta - x_(2);
        const Vec4 next = a_ * x_ + b_ * (o.u - c_.lambda * f) + l_ * innovation;
        x_ = next;
        return o;
    }

    // [x_hat, v_hat, theta_hat, omega_hat] the next step uses.
    const Vec4& estimate() const { return x_; }

private:
    void interpolate(S rope)
    {
        const int n = table_.count;
        int idx = 0;  // first length >= rope (numpy.searchsorted, side left)
        while (idx < n && table_.length[idx] < rope) ++idx;
        int i = idx - 1;
        i = i < 0 ? 0 : (i > n - 2 ? n - 2 : i);
        S s = (rope - table_.length[i]) / (table_.length[i + 1] - table_.length[i]);
        s = s < S(0) ? S(0) : (s > S(1) ? S(1) : s);
        const S r = S(1) - s;
        a_ = r * table_.a[i] + s * table_.a[i + 1];
        b_ = r * table_.b[i] + s * table_.b[i + 1];
        k_ = r * table_.k[i] + s * table_.k[i + 1];
        l_ = r * table_.l[i] + s * table_.l[i + 1];
    }

    Table table_{};
    TravelConstants<S> c_{};
    Vec4 x_{Vec4::Zero()};
    Eigen::Matrix<S, 4, 4> a_{};
    Eigen::Matrix<S, 4, 1> b_{};
    Eigen::Matrix<S, 1, 4> k_{};
    Eigen::Matrix<S, 4, 2> l_{};
};

}  // namespace baselines
}  // namespace crane_servo

#endif  // CRANE_SERVO_BASELINES_LQR_TRAVEL_HPP
