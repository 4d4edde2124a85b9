/* The native build's stand-in for <avr/io.h>: the few registers the firmware's own
 * files name, as plain bytes (the simavr host's registers are the host here). */
#ifndef NATIVE_AVR_IO_H
#define NATIVE_AVR_IO_H
#include <stdint.h>
extern uint8_t native_gpior[3];
#define GPIOR0 (native_gpior[0])
#define GPIOR1 (native_gpior[1])
#define GPIOR2 (native_gpior[2])
#define _BV(bit) (1u << (bit))
#endif
