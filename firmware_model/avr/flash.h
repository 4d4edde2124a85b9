/* The EEPROM, laid out as the model's flash file (firmware_model/flash.py):
 * config slot A, config slot B, KB copy A, KB copy B. */
#ifndef FLASH_H
#define FLASH_H

#include <stdbool.h>
#include <stdint.h>

#include "cfgimage.h"

typedef struct {
    int8_t slot;          /* 0 = A, 1 = B, -1 = factory defaults */
    uint32_t generation;
    uint8_t status;       /* FS_* bits */
} boot_config_t;

typedef struct {
    int8_t slot;          /* -1: no copy saved */
    uint32_t generation;
    uint8_t status;
} saved_kb_t;

/* The newest slot whose generation and image check (the image into `image`,
 * parsed into *cfg); the factory image if none does.  `status` starts from the
 * bits the caller passes (FORMATTED at the first boot of a repaired file). */
void flash_load_config(uint8_t status, boot_config_t *bc, uint8_t *image, config_t *cfg);
void flash_begin_slot(uint8_t slot);
void flash_write_slot_data(uint8_t slot, uint16_t offset, const uint8_t *data, uint8_t n);
uint8_t flash_read_slot_byte(uint8_t slot, uint16_t offset);
void flash_activate_slot(uint8_t slot, uint32_t generation);
void flash_store_factory_config(void);
/* The newest KB copy that checks, loaded into the tables; empty when none does. */
void flash_load_kb(saved_kb_t *saved);
/* Save the tables into the copy not holding `saved`; false if they do not fit one. */
bool flash_save_kb(saved_kb_t *saved);

#endif
