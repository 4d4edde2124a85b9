/* The DJSM runtime of DESIGN section 4 (firmware_model/learner.py): decide, hold,
 * classify, with the switches of the config's feature bits. */
#ifndef LEARNER_H
#define LEARNER_H

#include <stdbool.h>
#include <stdint.h>

#include "cfgimage.h"

typedef struct {
    uint8_t action;
    uint8_t source;
} decision_t;

typedef struct {
    uint8_t mode;
    uint32_t t_ms;            /* the t_ms of the tick being handled (events carry it) */
    uint32_t unknown_states;
    uint16_t homes;
} learner_public_t;
extern learner_public_t learner;

void learner_init(const config_t *cfg);
void learner_set_mode(uint8_t mode, uint32_t t_ms);
void learner_homed(void);
decision_t learner_on_sensors(uint32_t t_ms, const uint16_t adc[4]);
decision_t learner_on_teach(uint32_t t_ms, const uint16_t adc[4], uint8_t action);

/* What the runtime sends, implemented by the board. */
void emit_event(uint32_t t_ms, uint8_t kind, uint8_t sign, uint8_t rule, uint16_t word);
void emit_home(uint32_t t_ms);

#endif
