/* EEPROM slots and copies, byte-compatible with the model's flash file.
 *
 * Before every write sequence the TX ring is drained: the simavr host program
 * saves the EEPROM to the flash file whenever the firmware starts to send, so a
 * sequence lands in the file whole, with the answer that follows it, just as each
 * of the model's writes is one pwrite(). */
#include <avr/eeprom.h>
#include <avr/pgmspace.h>
#include <string.h>

#include "avr_config.h"
#include "flash.h"
#include "frame.h"
#include "kb.h"
#include "uart.h"

static const uint8_t factory_image[IMAGE_SIZE] PROGMEM = {FACTORY_IMAGE_BYTES};
static const uint16_t config_slots[2] = {MM_SLOT_A_OFFSET, MM_SLOT_B_OFFSET};
static const uint16_t kb_slots[2] = {MM_KB_A_OFFSET, MM_KB_B_OFFSET};

static uint32_t ee_u32(uint16_t addr)
{
    return eeprom_read_dword((const uint32_t *)addr);
}

static void ee_write(uint16_t addr, const void *src, uint16_t n)
{
    eeprom_update_block(src, (void *)addr, n);
}

/* 0 when the header is erased or zero (an empty slot), 1 when it checks, 2 when damaged. */
static uint8_t slot_header(uint8_t slot, uint32_t *generation)
{
    uint16_t base = config_slots[slot];
    uint32_t gen = ee_u32(base), check = ee_u32(base + 4);
    if ((gen == 0xFFFFFFFFUL && check == 0xFFFFFFFFUL) || (gen == 0 && check == 0))
        return 0;
    if (gen == 0 || gen == 0xFFFFFFFFUL || (gen ^ check) != 0xFFFFFFFFUL)
        return 2;
    *generation = gen;
    return 1;
}

static bool slot_image_ok(uint8_t slot, uint8_t *image)
{
    eeprom_read_block(image, (const void *)(config_slots[slot] + MM_SLOT_HEADER), IMAGE_SIZE);
    uint16_t capacity[4];
    image_capacity(image, capacity);
    return config_parse(image, IMAGE_SIZE, 0) == 0 && capacity_fits(capacity);
}

void flash_load_config(uint8_t status, boot_config_t *bc, uint8_t *image, config_t *cfg)
{
    int8_t best = -1;
    uint32_t best_gen = 0;
    for (uint8_t slot = 0; slot < 2; slot++) {
        uint32_t gen = 0;
        uint8_t head = slot_header(slot, &gen);
        if (head == 0)
            continue;
        if (head == 2 || !slot_image_ok(slot, image)) {
            status |= slot == 0 ? FS_SLOT_A_BAD : FS_SLOT_B_BAD;
            continue;
        }
        if (best < 0 || gen > best_gen) {
            best = (int8_t)slot;
            best_gen = gen;
        }
    }
    if (best < 0) {
        status |= FS_NO_VALID_CONFIG;
        memcpy_P(image, factory_image, IMAGE_SIZE);
    } else {
        eeprom_read_block(image, (const void *)(config_slots[best] + MM_SLOT_HEADER), IMAGE_SIZE);
    }
    config_parse(image, IMAGE_SIZE, cfg);
    bc->slot = best;
    bc->generation = best_gen;
    bc->status = status;
}

void flash_begin_slot(uint8_t slot)
{
    static const uint8_t zeros[MM_SLOT_HEADER] = {0};
    uart_flush();
    ee_write(config_slots[slot], zeros, MM_SLOT_HEADER);
}

void flash_write_slot_data(uint8_t slot, uint16_t offset, const uint8_t *data, uint8_t n)
{
    uart_flush();
    ee_write(config_slots[slot] + MM_SLOT_HEADER + offset, data, n);
}

uint8_t flash_read_slot_byte(uint8_t slot, uint16_t offset)
{
    return eeprom_read_byte((const uint8_t *)(config_slots[slot] + MM_SLOT_HEADER + offset));
}

void flash_activate_slot(uint8_t slot, uint32_t generation)
{
    /* The atomic switch: one 8-byte write makes the slot the newest valid copy. */
    uint8_t head[MM_SLOT_HEADER];
    put_u32(head, generation);
    put_u32(head + 4, generation ^ 0xFFFFFFFFUL);
    uart_flush();
    ee_write(config_slots[slot], head, MM_SLOT_HEADER);
}

void flash_store_factory_config(void)
{
    uint8_t chunk[IMAGE_SIZE / 4];
    flash_begin_slot(0);
    for (uint8_t off = 0; off < IMAGE_SIZE; off += sizeof chunk) {
        memcpy_P(chunk, factory_image + off, sizeof chunk);
        flash_write_slot_data(0, off, chunk, sizeof chunk);
    }
    flash_activate_slot(0, 1);
}

/* --- knowledge-base copies: magic "DJKB" | generation u32 | counts u16[4] | words | crc32 --- */

static bool kb_copy_ok(uint8_t slot, uint32_t *generation, uint16_t counts[4], uint8_t *status)
{
    uint16_t base = kb_slots[slot];
    uint32_t magic = ee_u32(base);
    if (magic == 0xFFFFFFFFUL || magic == 0)
        return false;  /* never written */
    uint32_t words = 0;
    for (uint8_t t = 0; t < 4; t++) {
        counts[t] = eeprom_read_word((const uint16_t *)(base + 8 + 2 * t));
        words += counts[t];
    }
    uint32_t end = MM_KB_HEADER + MM_WORD_BYTES * words;
    if (magic != KB_MAGIC_U32 || end + MM_KB_TRAILER > MM_KB_SLOT_SIZE) {
        *status |= FS_KB_BAD;
        return false;
    }
    uint32_t crc = 0xFFFFFFFFUL;
    for (uint16_t i = 0; i < end; i++)
        crc = crc32_update(crc, eeprom_read_byte((const uint8_t *)(base + i)));
    if ((crc ^ 0xFFFFFFFFUL) != ee_u32(base + end)) {
        *status |= FS_KB_BAD;
        return false;
    }
    *generation = ee_u32(base + 4);
    return true;
}

void flash_load_kb(saved_kb_t *saved)
{
    uint8_t status = 0;
    int8_t best = -1;
    uint32_t best_gen = 0;
    uint16_t best_counts[4] = {0, 0, 0, 0};
    for (uint8_t slot = 0; slot < 2; slot++) {
        uint32_t gen;
        uint16_t counts[4];
        if (!kb_copy_ok(slot, &gen, counts, &status))
            continue;
        if (best < 0 || gen > best_gen) {
            best = (int8_t)slot;
            best_gen = gen;
            memcpy(best_counts, counts, sizeof counts);
        }
    }
    kb_clear();
    if (best >= 0) {
        /* As KnowledgeBase.load: each table filled as stored, what does not fit is lost. */
        uint16_t addr = kb_slots[best] + MM_KB_HEADER;
        for (uint8_t t = 0; t < 4; t++)
            for (uint16_t i = 0; i < best_counts[t]; i++, addr += 2)
                table_append(&kb_tables[t], eeprom_read_word((const uint16_t *)addr));
    }
    saved->slot = best;
    saved->generation = best_gen;
    saved->status = status;
}

bool flash_save_kb(saved_kb_t *saved)
{
    uint8_t slot = saved->slot < 0 ? 0 : (uint8_t)(1 - saved->slot);
    uint32_t generation = saved->generation + 1;
    uint8_t head[MM_KB_HEADER];
    uint16_t words = 0;
    put_u32(head, KB_MAGIC_U32);
    put_u32(head + 4, generation);
    for (uint8_t t = 0; t < 4; t++) {
        put_u16(head + 8 + 2 * t, kb_tables[t].count);
        words += kb_tables[t].count;
    }
    uint16_t end = MM_KB_HEADER + MM_WORD_BYTES * words;
    if (end + MM_KB_TRAILER > MM_KB_SLOT_SIZE)
        return false;
    uint16_t base = kb_slots[slot];
    uint32_t crc = 0xFFFFFFFFUL;
    uart_flush();
    ee_write(base, head, MM_KB_HEADER);
    for (uint8_t i = 0; i < MM_KB_HEADER; i++)
        crc = crc32_update(crc, head[i]);
    uint16_t addr = base + MM_KB_HEADER;
    for (uint8_t t = 0; t < 4; t++) {
        const table_t *tb = &kb_tables[t];
        for (uint16_t i = 0; i < tb->count; i++, addr += 2) {
            uint16_t w = tb->w[i];
            eeprom_update_word((uint16_t *)addr, w);
            crc = crc32_update(crc, (uint8_t)w);
            crc = crc32_update(crc, (uint8_t)(w >> 8));
        }
    }
    eeprom_update_dword((uint32_t *)addr, crc ^ 0xFFFFFFFFUL);
    saved->slot = (int8_t)slot;
    saved->generation = generation;
    saved->status = 0;
    return true;
}
