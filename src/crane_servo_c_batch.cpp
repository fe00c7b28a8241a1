// Batch step of the C ABI (crane_servo.h, "Batch step"): one public cs_step_* call per element
// over caller-owned arrays, so a batch gives by construction the results of N single steps.
// Nothing is allocated; every element gets its own status and the elements are independent
// (a failing one does not stop the others).
#include "crane_servo/crane_servo.h"

namespace {

template <typename Handle, typename T, typename Step>
cs_status step_batch(Handle* const* ctl, const T* y, size_t n, T* u, int32_t* status,
                     size_t* first, Step step)
{
    if (first != nullptr) {
        *first = n;
    }
    if (ctl == nullptr || y == nullptr || u == nullptr) {
        if (first != nullptr) {
            *first = 0;
        }
        return CS_ERR_NULL;
    }
    cs_status result = CS_OK;
    for (size_t i = 0; i < n; ++i) {
        cs_status s = CS_ERR_NULL;
        if (ctl[i] != nullptr) {
            s = step(ctl[i], y[3 * i], y[3 * i + 1], y[3 * i + 2], u + 2 * i);
        } else {
            u[2 * i] = T(0);
            u[2 * i + 1] = T(0);
        }
        if (status != nullptr) {
            status[i] = static_cast<int32_t>(s);
        }
        if (s != CS_OK && result == CS_OK) {
            result = s;
            if (first != nullptr) {
                *first = i;
            }
        }
    }
    return result;
}

}  // namespace

extern "C" {

cs_status cs_step_batch_d(cs_controller_d* const* ctl, const double* y, size_t n, double* u,
                          int32_t* status, size_t* first)
{
    return step_batch(ctl, y, n, u, status, first, cs_step_d);
}

cs_status cs_step_batch_f(cs_controller_f* const* ctl, const float* y, size_t n, float* u,
                          int32_t* status, size_t* first)
{
    return step_batch(ctl, y, n, u, status, first, cs_step_f);
}

cs_status cs_step_batch_q(cs_controller_q* const* ctl, const double* y, size_t n, double* u,
                          int32_t* status, size_t* first)
{
    return step_batch(ctl, y, n, u, status, first, cs_step_q);
}

}  // extern "C"
