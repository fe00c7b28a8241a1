#include "fmt.h"

#include "hal.h"

char* fmt_u32(char* buf, uint32_t v) {
    char tmp[10];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + (v % 10u));
        v /= 10u;
    } while (v != 0u);
    int i = 0;
    while (n > 0) {
        buf[i++] = tmp[--n];
    }
    buf[i] = '\0';
    return buf;
}

char* fmt_x100(char* buf, uint32_t v) {
    char* p = fmt_u32(buf, v / 100u);
    while (*p != '\0') {
        ++p;
    }
    uint32_t frac = v % 100u;
    p[0] = '.';
    p[1] = (char)('0' + frac / 10u);
    p[2] = (char)('0' + frac % 10u);
    p[3] = '\0';
    return buf;
}

void log_kv(const char* key, uint32_t value) {
    char buf[12];
    hal_log(key);
    hal_log("=");
    hal_log(fmt_u32(buf, value));
    hal_log(" ");
}

void log_kv_x100(const char* key, uint32_t value_x100) {
    char buf[16];
    hal_log(key);
    hal_log("=");
    hal_log(fmt_x100(buf, value_x100));
    hal_log(" ");
}
