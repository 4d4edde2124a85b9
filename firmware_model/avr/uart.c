/* UART0 driver: the RX interrupt fills a 128-byte ring that the superloop drains,
 * the UDRE interrupt empties a 256-byte ring that frames are encoded into. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <util/atomic.h>

#include "avr_config.h"
#include "uart.h"

static uint8_t rx_ring[MM_UART_RX_RING];
static volatile uint8_t rx_head;  /* written by the ISR */
static uint8_t rx_tail;           /* written by the superloop */

static uint8_t tx_ring[MM_UART_TX_RING];
static uint8_t tx_head;               /* next free byte, superloop */
static volatile uint8_t tx_tail;      /* next byte to send, ISR */
static volatile uint16_t tx_count;    /* 0..256: a full ring has head == tail */
static volatile bool tx_sent;         /* a byte went to UDR0 since TXC0 was cleared */

uint16_t uart_rx_overflow __attribute__((section(".noinit")));
uint16_t uart_tx_overflow __attribute__((section(".noinit")));

void uart_init(void)
{
    /* U2X0 first: simavr fixes the baud rate when UBRR0L is written. */
    UCSR0A = _BV(U2X0);
    UBRR0H = (uint8_t)(UART_UBRR >> 8);
    UBRR0L = (uint8_t)UART_UBRR;
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  /* 8N1 */
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

ISR(USART_RX_vect)
{
    uint8_t b = UDR0;
    uint8_t head = rx_head;
    if ((uint8_t)(head - rx_tail) >= MM_UART_RX_RING) {
        uart_rx_overflow++;  /* the superloop fell behind: the byte is lost, as an overrun */
        return;
    }
    rx_ring[head & UART_RX_MASK] = b;
    rx_head = head + 1;
}

ISR(USART_UDRE_vect)
{
    if (tx_count == 0) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);  /* nothing to send: stop the interrupt */
        return;
    }
    uint8_t tail = tx_tail;
    /* Clear TXC0 (write one) with every byte, so uart_flush() sees the last one. */
    UCSR0A = _BV(U2X0) | _BV(TXC0);
    UDR0 = tx_ring[tail];
    tx_sent = true;
    tx_tail = tail + 1;
    tx_count--;
}

uint8_t uart_rx_count(void)
{
    return (uint8_t)(rx_head - rx_tail);
}

uint8_t uart_getc(void)
{
    uint8_t b = rx_ring[rx_tail & UART_RX_MASK];
    rx_tail++;
    return b;
}

static uint16_t tx_free(void)
{
    uint16_t used;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { used = tx_count; }
    return MM_UART_TX_RING - used;
}

bool uart_reserve(uint16_t n)
{
    if (n > MM_UART_TX_RING) {
        uart_tx_overflow++;
        return false;
    }
    /* As the model's queue(): a frame that does not fit waits for the ring to drain. */
    while (tx_free() < n) {
        cli();
        if (tx_count > MM_UART_TX_RING - n) {
            sleep_enable();
            sei();
            sleep_cpu();  /* the next UDRE interrupt wakes us */
            sleep_disable();
        }
        sei();
    }
    return true;
}

void uart_put_at(uint16_t i, uint8_t b)
{
    /* Bytes beyond tx_count are not the ISR's until published: safe to write in any order. */
    tx_ring[(uint8_t)(tx_head + i)] = b;
}

void uart_publish(uint16_t n)
{
    tx_head = (uint8_t)(tx_head + n);
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { tx_count += n; }
    UCSR0B |= _BV(UDRIE0);
}

void uart_flush(void)
{
    for (;;) {
        uint16_t left;
        bool sent;
        ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { left = tx_count; sent = tx_sent; }
        if (left == 0 && (!sent || (UCSR0A & _BV(TXC0))))
            return;
    }
}
