/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The deck SPI/GPIO/EXTI shim for the host build of Bitcraze's Loco path (host_deck.h), and the
 * platform functions that path calls from modules the host build does not compile. */
#include "host_deck.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "FreeRTOS.h"
#include "task.h"
#include "deck.h"
#include "log.h"
#include "cfassert.h"
#include "configblock.h"
#include "console.h"
#include "crtp_localization_service.h"
#include "mem.h"
#include "system.h"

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

/* system.c: the self-test passed long ago (docs/crazyflie.md §1.5). */
void systemWaitStart(void) {}

/* mem.c, log.c: nothing reads the deck's memory; the estimate the TDoA3 tag would transmit in
 * hybrid mode is 0. crtp_localization_service.c: TWR ranges go nowhere. */
void memoryRegisterHandler(const MemoryHandlerDef_t *handlerDef) { (void)handlerDef; }
logVarId_t logGetVarId(const char *group, const char *name)
{
  (void)group;
  (void)name;
  return 0;
}
float logGetFloat(logVarId_t varid)
{
  (void)varid;
  return 0.0f;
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

/* configblock.c: the default radio address (lpsTwrTag.c takes its tag address from it). */
uint64_t configblockGetRadioAddress(void)
{
  return 0xE7E7E7E7E7ull;
}

void locSrvSendRangeFloat(uint8_t id, float range)
{
  (void)id;
  (void)range;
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
