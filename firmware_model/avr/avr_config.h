/* Named constants of the ATmega328P build that are not the model's (those are in
 * djsm_layout.h, generated from it).  One place for every number of the port. */
#ifndef AVR_CONFIG_H
#define AVR_CONFIG_H

#include <avr/io.h>
#include <stdint.h>
#include "djsm_layout.h"

/* UART0: 115200 baud 8N1 from a 16 MHz crystal.  With U2X0 the divider is
 * F_CPU / (8 * (UBRR + 1)) = 117 647 baud (+2.1 %), the value every 16 MHz
 * Arduino uses; without U2X0 the nearest divider is 3.5 % off. */
#define UART_BAUD               115200UL
#define UART_UBRR               16

/* The rings are powers of two so that an index wraps with a mask. */
#define UART_RX_MASK            (MM_UART_RX_RING - 1)
#if (MM_UART_RX_RING & UART_RX_MASK) != 0 || MM_UART_RX_RING > 256
#error "the RX ring must be a power of two of at most 256 bytes"
#endif
#if MM_UART_TX_RING != 256
#error "the TX ring's uint8_t indices wrap at 256: it must be 256 bytes"
#endif

/* Registers the simavr host program reads or writes; on a real board they are
 * general-purpose I/O registers nobody looks at, so the same binary runs there.
 *   SIM_FLAGS_REG  set by the host program before the first instruction at power-on:
 *                  what it found of the flash file (a real part cannot know a file).
 *   SIM_TRACE_REG  written at the start (TRACE_FRAME_START) and end (the frame's
 *                  type) of every frame handled: the cycle counter between the two
 *                  writes is the cost of a control tick.
 *   SIM_IDLE_REG   written just before the CPU sleeps with nothing left to do. */
#define SIM_FLAGS_REG           GPIOR0
#define SIM_TRACE_REG           GPIOR1
#define SIM_IDLE_REG            GPIOR2
#define SIM_FLAG_FORMATTED      0x01  /* the file was missing or not 1024 bytes: repaired */
#define SIM_FLAG_HAD_BYTES      0x02  /* ... and it held some bytes (a file cut short) */
#define TRACE_FRAME_START       0xFF

/* RAM reported in HELLO: the linker's static data (data + bss + noinit) plus this
 * much stack.  `make firmware` measures the deepest stack of a workload that runs
 * every handler and fails the build if that exceeds this reserve. */
#define AVR_STACK_RESERVE       MM_STACK_RESERVE

/* After CFG_COMMIT the runtime reboots by the watchdog (the shortest timeout). */
#define COMMIT_RESET_WDTO       WDTO_15MS

#endif
