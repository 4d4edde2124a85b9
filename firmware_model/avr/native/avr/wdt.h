/* The watchdog reset after CFG_COMMIT: the native build unwinds to the host's call
 * (native.c), which powers the runtime up again as the part's reset would. */
#ifndef NATIVE_AVR_WDT_H
#define NATIVE_AVR_WDT_H
#define WDTO_15MS 0
void native_watchdog_reset(void) __attribute__((noreturn));
#define wdt_enable(timeout) native_watchdog_reset()
#endif
