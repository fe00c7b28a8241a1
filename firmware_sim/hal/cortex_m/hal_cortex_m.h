/* What a Cortex-M board file provides to hal_cortex_m.c. */
#ifndef CRANE_SERVO_FW_HAL_CORTEX_M_H
#define CRANE_SERVO_FW_HAL_CORTEX_M_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Processor clock feeding SysTick (CLKSOURCE = 1) [Hz]. */
uint32_t hal_board_cpu_hz(void);
/* Clocks, UART, I/O. */
void hal_board_init(void);

#ifdef __cplusplus
}
#endif

#endif
