/* QEMU mps2-an386 (Cortex-M4F), hw/arm/mps2.c: ZBT SSRAM1 4 MiB at 0x00000000 (code, the
 * vector table at 0), ZBT SSRAM2/3 4 MiB at 0x20000000 (data). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 4M
}
STACK_SIZE = 0x2000;
INCLUDE cortex_m_sections.ld
