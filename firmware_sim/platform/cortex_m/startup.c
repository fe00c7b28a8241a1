/*
 * Startup code for the Cortex-M images (mps2-an385 M3, mps2-an386 M4F, microbit nRF51 M0):
 * vector table, Reset_Handler (copy .data, zero .bss, enable the FPU on M4F, run the static
 * constructors of .preinit_array/.init_array, call main, report its status), default handlers.
 * No C library start files are linked (-nostartfiles): nothing here calls into newlib.
 */
#include <stdint.h>

/* Symbols of the linker scripts (cortex_m_sections.ld). */
extern uint32_t __data_load__[];
extern uint32_t __data_start__[];
extern uint32_t __data_end__[];
extern uint32_t __bss_start__[];
extern uint32_t __bss_end__[];
extern uint32_t __stack_top__[];
typedef void (*init_fn)(void);
extern init_fn __preinit_array_start[];
extern init_fn __preinit_array_end[];
extern init_fn __init_array_start[];
extern init_fn __init_array_end[];

extern int main(int argc, char** argv);
/* Provided by the board HAL: ends the program (semihosting SYS_EXIT under QEMU). */
extern void hal_exit(int status) __attribute__((noreturn));

void Reset_Handler(void) __attribute__((noreturn));
void Default_Handler(void);

#define WEAK_ALIAS __attribute__((weak, alias("Default_Handler")))
void NMI_Handler(void) WEAK_ALIAS;
void HardFault_Handler(void) WEAK_ALIAS;
void MemManage_Handler(void) WEAK_ALIAS;
void BusFault_Handler(void) WEAK_ALIAS;
void UsageFault_Handler(void) WEAK_ALIAS;
void SVC_Handler(void) WEAK_ALIAS;
void DebugMon_Handler(void) WEAK_ALIAS;
void PendSV_Handler(void) WEAK_ALIAS;
void SysTick_Handler(void) WEAK_ALIAS;
void IRQ_Handler(void) WEAK_ALIAS; /* every external interrupt (none is enabled by default) */

#define N_EXTERNAL_IRQS 32

typedef void (*vector_fn)(void);
typedef union {
    vector_fn handler;
    uint32_t* stack;
} vector_entry;

__attribute__((section(".isr_vector"), used)) const vector_entry g_vector_table[16 + N_EXTERNAL_IRQS] = {
    {.stack = __stack_top__},
    {.handler = Reset_Handler},
    {.handler = NMI_Handler},
    {.handler = HardFault_Handler},
    {.handler = MemManage_Handler},  /* reserved on Cortex-M0 */
    {.handler = BusFault_Handler},   /* reserved on Cortex-M0 */
    {.handler = UsageFault_Handler}, /* reserved on Cortex-M0 */
    {.handler = 0},
    {.handler = 0},
    {.handler = 0},
    {.handler = 0},
    {.handler = SVC_Handler},
    {.handler = DebugMon_Handler},
    {.handler = 0},
    {.handler = PendSV_Handler},
    {.handler = SysTick_Handler},
    [16 ... 16 + N_EXTERNAL_IRQS - 1] = {.handler = IRQ_Handler},
};

void Reset_Handler(void) {
#if defined(__ARM_FP)
    /* CPACR: full access to CP10 and CP11 (the FPU) before any floating-point instruction. */
    volatile uint32_t* const cpacr = (volatile uint32_t*)0xE000ED88u;
    *cpacr |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    /* The loops use volatile pointers so that gcc does not turn them into memcpy/memset
     * calls before .data exists (harmless here, but keeps Reset_Handler self-contained). */
    volatile uint32_t* src = __data_load__;
    for (volatile uint32_t* dst = __data_start__; dst < __data_end__;) {
        *dst++ = *src++;
    }
    for (volatile uint32_t* dst = __bss_start__; dst < __bss_end__;) {
        *dst++ = 0u;
    }
    for (init_fn* f = __preinit_array_start; f < __preinit_array_end; ++f) {
        (*f)();
    }
    for (init_fn* f = __init_array_start; f < __init_array_end; ++f) {
        (*f)();
    }
    hal_exit(main(0, 0));
}

/* An unexpected exception: stop with a distinctive status (QEMU exits with it). */
void Default_Handler(void) { hal_exit(0x7F); }
