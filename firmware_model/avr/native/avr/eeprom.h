/* The EEPROM of the native build: the flash file's 1024 bytes in memory, every write
 * also written through to the file (native.c), as the model's pwrite does. */
#ifndef NATIVE_AVR_EEPROM_H
#define NATIVE_AVR_EEPROM_H
#include <stddef.h>
#include <stdint.h>
uint8_t eeprom_read_byte(const uint8_t *addr);
uint16_t eeprom_read_word(const uint16_t *addr);
uint32_t eeprom_read_dword(const uint32_t *addr);
void eeprom_read_block(void *dst, const void *addr, size_t n);
void eeprom_update_block(const void *src, void *addr, size_t n);
void eeprom_update_word(uint16_t *addr, uint16_t value);
void eeprom_update_dword(uint32_t *addr, uint32_t value);
#endif
