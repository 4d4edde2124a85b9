/* The native build has no interrupts: the host calls in, one byte stream at a time. */
#ifndef NATIVE_AVR_INTERRUPT_H
#define NATIVE_AVR_INTERRUPT_H
#define cli() ((void)0)
#define sei() ((void)0)
#endif
