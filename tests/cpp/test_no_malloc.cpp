// No heap in the step: Eigen's runtime allocation guard is armed and every operator new is
// counted while a controller is configured, reset and driven through a whole move.
#define EIGEN_RUNTIME_NO_MALLOC
#include <Eigen/Core>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "crane_servo/servo.hpp"
#include "paper_config.hpp"

namespace {
std::atomic<long> g_news{0};
}  // namespace

void* operator new(std::size_t n)
{
    ++g_news;
    if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
    throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

template <typename S>
class NoMallocTest : public ::testing::Test {};
TYPED_TEST_SUITE(NoMallocTest, crane_servo_test::Scalars);

TYPED_TEST(NoMallocTest, ConfigureResetMoveAnd1400StepsNeverAllocate)
{
    using S = TypeParam;
    const crane_servo::Config<S> config = crane_servo_test::paper_config<S>();
    std::uint32_t ok_steps = 0U;
    S checksum = S(0);

    const long before = g_news.load();
    Eigen::internal::set_is_malloc_allowed(false);
    {
        crane_servo::ServoController<S> ctl;
        const bool configured = ctl.configure(config) == crane_servo::ConfigStatus::kOk;
        const bool reset = ctl.reset(S(0.05), S(0.25)) == crane_servo::Status::kOk;
        const bool moving = ctl.start_move(S(0.50), S(0.05), crane_servo::HoistZone::kAccelerating) ==
                            crane_servo::Status::kOk;
        for (std::uint32_t k = 0; configured && reset && moving && k < 1400U; ++k) {
            crane_servo::Axes<S> u;
            const S theta = S(0.02 * std::sin(0.01 * k));
            if (ctl.step(ctl.reference().position(0), ctl.reference().position(1), theta, u) ==
                crane_servo::Status::kOk) {
                ++ok_steps;
            }
            checksum = checksum + u(0) + u(1);
        }
    }
    Eigen::internal::set_is_malloc_allowed(true);
    const long after = g_news.load();

    EXPECT_EQ(ok_steps, 1400U);
    EXPECT_EQ(after - before, 0) << "operator new was called inside the controller";
    EXPECT_TRUE(std::isfinite(double(checksum)));
}

}  // namespace
