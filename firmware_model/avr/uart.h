/* UART0 with interrupt-driven fixed rings (memory map: uart_rx_ring, uart_tx_ring). */
#ifndef UART_H
#define UART_H

#include <stdbool.h>
#include <stdint.h>

void uart_init(void);
/* Bytes in the RX ring; uart_getc() takes the oldest (call only when one is there). */
uint8_t uart_rx_count(void);
uint8_t uart_getc(void);
/* Space for n more bytes in the TX ring, waiting (asleep) until the ISR makes it. */
bool uart_reserve(uint16_t n);
/* Byte i of the region uart_reserve() made room for, and publish n of them. */
void uart_put_at(uint16_t i, uint8_t b);
void uart_publish(uint16_t n);
/* Wait until every queued byte has left the shift register (before a reset). */
void uart_flush(void);

/* Counters that survive a watchdog reset, as the model's survive boot(). */
extern uint16_t uart_rx_overflow;  /* bytes lost to a full RX ring */
extern uint16_t uart_tx_overflow;  /* frames larger than the TX ring */

#endif
