/*
 * Board: Arm MPS2 with the AN385 (Cortex-M3) or AN386 (Cortex-M4F) FPGA image, as QEMU
 * emulates it (hw/arm/mps2.c): 25 MHz system clock, CMSDK APB UART0 at 0x40004000 (text out,
 * QEMU's first serial port). The board has no encoders or amplifiers: hal_read_encoders()
 * reads and hal_write_voltages() writes a small block of "I/O registers" in RAM
 * (g_mps2_io), where a debugger or a test can poke counts and watch voltages.
 */
#include "hal.h"
#include "hal_cortex_m.h"

#define MPS2_SYSCLK_HZ 25000000u

#define UART0_BASE 0x40004000u
#define UART0_DATA (*(volatile uint32_t*)(UART0_BASE + 0x00u))
#define UART0_STATE (*(volatile uint32_t*)(UART0_BASE + 0x04u))
#define UART0_CTRL (*(volatile uint32_t*)(UART0_BASE + 0x08u))
#define UART0_BAUDDIV (*(volatile uint32_t*)(UART0_BASE + 0x10u))
#define UART_STATE_TXFULL 1u
#define UART_CTRL_TXEN 1u

/* Stand-in I/O registers (see the header comment). */
struct mps2_io {
    int32_t encoder_counts[3];
    float voltages[2];
    uint32_t fault;
};
volatile struct mps2_io g_mps2_io;

#ifndef CRANE_SERVO_BOARD_NAME
#define CRANE_SERVO_BOARD_NAME "mps2"
#endif

const char* hal_board_name(void) { return CRANE_SERVO_BOARD_NAME; }

uint32_t hal_board_cpu_hz(void) { return MPS2_SYSCLK_HZ; }

void hal_board_init(void) {
    UART0_BAUDDIV = 16u; /* the minimum; QEMU ignores the rate */
    UART0_CTRL = UART_CTRL_TXEN;
}

void hal_log(const char* text) {
    for (; *text != '\0'; ++text) {
        while (UART0_STATE & UART_STATE_TXFULL) {
        }
        UART0_DATA = (uint8_t)*text;
    }
}

int hal_read_encoders(int32_t counts[3]) {
    for (int i = 0; i < 3; ++i) {
        counts[i] = g_mps2_io.encoder_counts[i];
    }
    return 0;
}

void hal_write_voltages(const float u[2]) {
    g_mps2_io.voltages[0] = u[0];
    g_mps2_io.voltages[1] = u[1];
}

void hal_set_fault(uint32_t faults) { g_mps2_io.fault = faults; }
