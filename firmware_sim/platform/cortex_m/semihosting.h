/*
 * Arm semihosting (the "Arm-compatible" interface QEMU implements with
 * -semihosting-config enable=on,target=native): BKPT 0xAB on M-profile, operation in r0,
 * pointer to the argument block in r1, result in r0. Only the calls the firmware needs.
 */
#ifndef CRANE_SERVO_FW_SEMIHOSTING_H
#define CRANE_SERVO_FW_SEMIHOSTING_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

enum {
    SH_SYS_OPEN = 0x01,
    SH_SYS_CLOSE = 0x02,
    SH_SYS_WRITE0 = 0x04,
    SH_SYS_WRITE = 0x05,
    SH_SYS_READ = 0x06,
    SH_SYS_FLEN = 0x0C,
    SH_SYS_GET_CMDLINE = 0x15,
    SH_SYS_EXIT = 0x18,
    SH_SYS_EXIT_EXTENDED = 0x20
};

/* SYS_OPEN modes (ISO C fopen modes in the order of the spec). */
enum { SH_MODE_RB = 1, SH_MODE_WB = 5 };

/* ADP_Stopped_ApplicationExit: the reason code for a normal program exit. */
#define SH_ADP_STOPPED_APPLICATION_EXIT 0x20026u

/* Returns a handle >= 0, or -1. */
int sh_open(const char* name, int mode);
int sh_close(int fd);
/* Return the number of bytes transferred (the spec returns the bytes NOT transferred). */
uint32_t sh_read(int fd, void* buf, uint32_t n);
uint32_t sh_write(int fd, const void* buf, uint32_t n);
void sh_write0(const char* text);
/* Fills buf with the command line (NUL-terminated); returns 0 on success. */
int sh_get_cmdline(char* buf, uint32_t size);
/* Ends the simulation; QEMU exits with `status`. */
__attribute__((noreturn)) void sh_exit(int status);

#ifdef __cplusplus
}
#endif

#endif
