/* The DJSM line-robot firmware for the ATmega328P: boot, then the superloop that
 * moves bytes from the RX ring through the frame decoder into the dispatch, and
 * sleeps whenever there is nothing to do (any interrupt wakes it). */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>

#include "avr/avr_mcu_section.h"
#include "avr_config.h"
#include "board.h"
#include "frame.h"
#include "uart.h"

/* Tells simavr the part and its clock; stripped from the HEX for a real board. */
AVR_MCU(F_CPU, "atmega328p");

static uint8_t reset_cause __attribute__((section(".noinit")));

/* Runs before the C runtime: a watchdog reset leaves the watchdog running with its
 * shortest timeout, so it is stopped before anything else can take 15 ms. */
void early_init(void) __attribute__((naked, used, section(".init3")));
void early_init(void)
{
    reset_cause = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

int main(void)
{
    /* What the simavr host program found of the flash file (0 on a real board). */
    uint8_t sim_flags = SIM_FLAGS_REG;
    SIM_FLAGS_REG = 0;
    bool warm = (reset_cause & _BV(WDRF)) != 0;
    uart_init();
    set_sleep_mode(SLEEP_MODE_IDLE);  /* the UART keeps running in idle sleep */
    sei();
    board_start(warm, sim_flags);
    frame_t frame;
    for (;;) {
        while (uart_rx_count()) {
            if (decoder_feed(uart_getc(), &frame)) {
                SIM_TRACE_REG = TRACE_FRAME_START;
                board_dispatch(&frame);
                SIM_TRACE_REG = frame.type;
            }
        }
        /* Sleep unless a byte came in meanwhile; SEI's one-instruction delay makes
         * "sei; sleep" atomic, so a byte cannot slip in between check and sleep. */
        cli();
        if (!uart_rx_count()) {
            SIM_IDLE_REG = 1;
            sleep_enable();
            sei();
            sleep_cpu();
            sleep_disable();
        }
        sei();
    }
}
