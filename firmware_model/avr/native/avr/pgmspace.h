/* One address space on the host: program memory is read like any other. */
#ifndef NATIVE_AVR_PGMSPACE_H
#define NATIVE_AVR_PGMSPACE_H
#include <stdint.h>
#include <string.h>
#define PROGMEM
#define pgm_read_dword(addr) (*(const uint32_t *)(addr))
#define memcpy_P(dst, src, n) memcpy((dst), (src), (n))
#endif
