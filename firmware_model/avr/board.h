/* Boot and the dispatch of every frame (firmware_model/board.py). */
#ifndef BOARD_H
#define BOARD_H

#include <stdbool.h>
#include <stdint.h>

#include "frame.h"

/* Power-on (cold) or watchdog (warm) start: what survives a warm one is in .noinit. */
void board_start(bool warm, uint8_t sim_flags);
void board_dispatch(const frame_t *f);

#endif
