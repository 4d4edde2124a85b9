/* The config image (protocol/config_image.py, version 3): checked and parsed. */
#ifndef CFGIMAGE_H
#define CFGIMAGE_H

#include <stdbool.h>
#include <stdint.h>

/* The fields the runtime reads every tick, parsed out of the active image. */
typedef struct {
    uint8_t boot_mode;
    uint8_t conflict;
    uint64_t features;
    uint16_t target_table;
    uint32_t seed;
    uint16_t timeout_ms;
    uint16_t telemetry_period_ms;
    uint16_t threshold_on[4];
    uint16_t threshold_off[4];
    int16_t pwm[4][2];  /* (left, right) for F, B, L, R */
    uint16_t capacity[4];
} config_t;

/* FirmwareConfig.from_image: 0 for a good image (parsed into *cfg when not NULL),
 * else the NACK code (NACK_BAD_CRC or NACK_BAD_IMAGE). */
uint8_t config_parse(const uint8_t *image, uint16_t len, config_t *cfg);
/* memory_map.check_budget: whether tables of these capacities fit the part. */
bool capacity_fits(const uint16_t capacity[4]);
void image_capacity(const uint8_t *image, uint16_t capacity[4]);
/* protocol.target.compile_target: the truth table of an expression; false if it is not one. */
bool target_compile(const uint8_t *text, uint8_t len, uint16_t *table);

#endif
