/* avr-libc's CRC-16/XMODEM step (polynomial 0x1021), as its documentation gives it in C. */
#ifndef NATIVE_UTIL_CRC16_H
#define NATIVE_UTIL_CRC16_H
#include <stdint.h>
static inline uint16_t _crc_xmodem_update(uint16_t crc, uint8_t data)
{
    crc ^= (uint16_t)data << 8;
    for (int i = 0; i < 8; i++)
        crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
    return crc;
}
#endif
