/* QEMU microbit (nRF51822, Cortex-M0): flash 256 KiB at 0x00000000, RAM 16 KiB at
 * 0x20000000. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 256K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 16K
}
STACK_SIZE = 0x800;
INCLUDE cortex_m_sections.ld
