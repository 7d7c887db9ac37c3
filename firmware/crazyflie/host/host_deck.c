/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The deck SPI/GPIO/EXTI shim for the host builds of Bitcraze's Loco path (host_deck.h), the
 * console and assertion functions, and the memory FreeRTOS's statically allocated idle and timer
 * tasks run on (configSUPPORT_STATIC_ALLOCATION, as in the tree's FreeRTOSConfig.h). */
#include "host_deck.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "FreeRTOS.h"
#include "task.h"
#include "timers.h"
#include "deck.h"
#include "cfassert.h"
#include "console.h"

fake_dw1000_t host_dw1000;

/* deck_constants.h: a pin is an index; only its identity matters here. */
const deckPin_t DECK_GPIO_RX1 = {.id = 0};
const deckPin_t DECK_GPIO_TX1 = {.id = 1};
const deckPin_t DECK_GPIO_SDA = {.id = 2};
const deckPin_t DECK_GPIO_SCL = {.id = 3};
const deckPin_t DECK_GPIO_IO1 = {.id = 4};
const deckPin_t DECK_GPIO_IO2 = {.id = 5};
const deckPin_t DECK_GPIO_IO3 = {.id = 6};
const deckPin_t DECK_GPIO_IO4 = {.id = 7};
const deckPin_t DECK_GPIO_TX2 = {.id = 8};
const deckPin_t DECK_GPIO_RX2 = {.id = 9};
const deckPin_t DECK_GPIO_SCK = {.id = 10};
const deckPin_t DECK_GPIO_MISO = {.id = 11};
const deckPin_t DECK_GPIO_MOSI = {.id = 12};

static bool irq_seen; /* the IRQ level at the edge detector's last look */
static bool cs_low;
static bool cs_fresh; /* the next exchange is the first since the chip select went low */

void spiBegin(void) {}
void spiBeginTransaction(uint16_t baudRatePrescaler) { (void)baudRatePrescaler; }
void spiEndTransaction(void); /* deck_spi.h declares it without a prototype */
void spiEndTransaction(void) {}

bool spiExchange(size_t length, const uint8_t *data_tx, uint8_t *data_rx)
{
  if (cs_low) {
    fake_dw1000_spi(&host_dw1000, data_tx, data_rx, length, cs_fresh);
    cs_fresh = false;
    host_deck_poll_irq();
  }
  return true;
}

void host_deck_poll_irq(void)
{
  taskENTER_CRITICAL();
  bool level = fake_dw1000_irq(&host_dw1000);
  bool rose = level && !irq_seen;
  irq_seen = level;
  taskEXIT_CRITICAL();
  if (rose) {
    EXTI11_Callback();
  }
}

void pinMode(const deckPin_t pin, const uint32_t mode)
{
  (void)pin;
  (void)mode;
}

void digitalWrite(const deckPin_t pin, const uint32_t val)
{
  if (pin.id == DECK_GPIO_IO1.id) {
    cs_low = val == LOW;
    cs_fresh = cs_low;
    fake_dw1000_cs(&host_dw1000, cs_low);
  }
}

int digitalRead(const deckPin_t pin)
{
  return pin.id == DECK_GPIO_RX1.id && fake_dw1000_irq(&host_dw1000);
}

void SYSCFG_EXTILineConfig(uint8_t port_source, uint8_t pin_source)
{
  (void)port_source;
  (void)pin_source;
}

void EXTI_Init(EXTI_InitTypeDef *init) { (void)init; }

/* The Loco line's handler, as the STM32's EXTI would run it for a software interrupt (the app's
 * dw1000_bus.c raises it on a rising fake IRQ; docs/crazyflie.md §4.1). */
void EXTI_GenerateSWInterrupt(uint32_t EXTI_Line)
{
  if (EXTI_Line == EXTI_Line11) {
    EXTI11_Callback();
  }
}

/* console.c, eprintf.c: DEBUG_PRINT is eprintf(consolePutchar, ...); both go to stderr with the C
 * library's printf. glibc prints a NULL %s as "(null)": locodeck.c prints
 * algorithmsList[lpsMode_auto].name, which is NULL, at its first mode switch (docs/crazyflie.md
 * §9.2). */
int consolePutchar(int ch)
{
  return fputc(ch, stderr);
}

int eprintf(putc_t putcf, const char *fmt, ...)
{
  (void)putcf;
  va_list ap;
  va_start(ap, fmt);
  int n = vfprintf(stderr, fmt, ap);
  va_end(ap);
  return n;
}

void assertFail(char *exp, char *file, int line)
{
  fprintf(stderr, "assert failed: %s at %s:%d\n", exp, file, line);
  abort();
}

void vAssertCalled(const char *file, unsigned long line)
{
  fprintf(stderr, "FreeRTOS assert at %s:%lu\n", file, line);
  abort();
}

static StaticTask_t idle_tcb, timer_tcb;
static StackType_t idle_stack[configMINIMAL_STACK_SIZE];
static StackType_t timer_stack[configTIMER_TASK_STACK_DEPTH];

void vApplicationGetIdleTaskMemory(StaticTask_t **tcb, StackType_t **stack, uint32_t *words)
{
  *tcb = &idle_tcb;
  *stack = idle_stack;
  *words = configMINIMAL_STACK_SIZE;
}

void vApplicationGetTimerTaskMemory(StaticTask_t **tcb, StackType_t **stack, uint32_t *words)
{
  *tcb = &timer_tcb;
  *stack = timer_stack;
  *words = configTIMER_TASK_STACK_DEPTH;
}
