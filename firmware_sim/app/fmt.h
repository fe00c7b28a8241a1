/* Tiny text formatting for the firmware's logs (no printf anywhere in the image). */
#ifndef CRANE_SERVO_FW_FMT_H
#define CRANE_SERVO_FW_FMT_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Decimal text of v into buf (at least 11 bytes); returns buf. */
char* fmt_u32(char* buf, uint32_t v);
/* v / 100 with two decimals ("123.45") into buf (at least 14 bytes); returns buf. */
char* fmt_x100(char* buf, uint32_t v);
/* hal_log of "key=value " pairs. */
void log_kv(const char* key, uint32_t value);
void log_kv_x100(const char* key, uint32_t value_x100);

#ifdef __cplusplus
}
#endif

#endif
