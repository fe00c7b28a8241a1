/* Arm semihosting calls, see semihosting.h. */
#include "semihosting.h"

#include <string.h>

static inline int sh_call(int op, const void* arg) {
    register int r0 __asm__("r0") = op;
    register const void* r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

int sh_open(const char* name, int mode) {
    uint32_t args[3] = {(uint32_t)(uintptr_t)name, (uint32_t)mode, (uint32_t)strlen(name)};
    return sh_call(SH_SYS_OPEN, args);
}

int sh_close(int fd) {
    uint32_t args[1] = {(uint32_t)fd};
    return sh_call(SH_SYS_CLOSE, args);
}

uint32_t sh_read(int fd, void* buf, uint32_t n) {
    uint32_t args[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, n};
    uint32_t not_read = (uint32_t)sh_call(SH_SYS_READ, args);
    return not_read > n ? 0u : n - not_read;
}

uint32_t sh_write(int fd, const void* buf, uint32_t n) {
    uint32_t args[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, n};
    uint32_t not_written = (uint32_t)sh_call(SH_SYS_WRITE, args);
    return not_written > n ? 0u : n - not_written;
}

void sh_write0(const char* text) { (void)sh_call(SH_SYS_WRITE0, text); }

int sh_get_cmdline(char* buf, uint32_t size) {
    uint32_t args[2] = {(uint32_t)(uintptr_t)buf, size};
    int r = sh_call(SH_SYS_GET_CMDLINE, args);
    if (r != 0 && size > 0) {
        buf[0] = '\0';
    }
    return r;
}

void sh_exit(int status) {
    /* SYS_EXIT_EXTENDED carries the exit code on AArch32 (plain SYS_EXIT only tells
     * success from failure); QEMU supports both. */
    uint32_t args[2] = {SH_ADP_STOPPED_APPLICATION_EXIT, (uint32_t)status};
    (void)sh_call(SH_SYS_EXIT_EXTENDED, args);
    /* Fallback if the host does not know the extended call: plain SYS_EXIT tells only
     * success (ApplicationExit) from failure (RunTimeErrorUnknown, 0x20023). */
    (void)sh_call(SH_SYS_EXIT, (const void*)(uintptr_t)(status == 0 ? SH_ADP_STOPPED_APPLICATION_EXIT
                                                                        : 0x20023u));
    for (;;) {
    }
}
