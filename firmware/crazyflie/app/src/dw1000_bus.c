/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "dw1000_bus.h"

#include <string.h>

#include "FreeRTOS.h"
#include "task.h"

#include "autoconf.h"
#include "deck_constants.h"
#include "deck_digital.h"
#include "deck_spi.h"
#include "stm32fxxx.h"

#include "fake_dw1000.h"

#include "app_counters.h"

/* The pins and EXTI line locodeck.c uses (its CS_PIN, GPIO_PIN_IRQ, EXTI_LineN; docs/crazyflie.md
 * §3 and §4.1). */
#ifdef CONFIG_DECK_LOCODECK_USE_ALT_PINS
#define LOCO_IRQ_PIN DECK_GPIO_IO2
#define LOCO_EXTI_LINE EXTI_Line5
#else
#define LOCO_IRQ_PIN DECK_GPIO_RX1
#define LOCO_EXTI_LINE EXTI_Line11
#endif
#define LOCO_CS_PIN DECK_GPIO_IO1

bool __real_spiExchange(size_t length, const uint8_t *data_tx, uint8_t *data_rx);
void __real_digitalWrite(const deckPin_t pin, const uint32_t val);
int __real_digitalRead(const deckPin_t pin);
bool __wrap_spiExchange(size_t length, const uint8_t *data_tx, uint8_t *data_rx);
void __wrap_digitalWrite(const deckPin_t pin, const uint32_t val);
int __wrap_digitalRead(const deckPin_t pin);

static fake_dw1000_t fake;
static bool fake_ready;  /* initialised on first use: the deck's init runs before appMain
                            (docs/crazyflie.md §1.5) */
static bool cs_low;      /* the Loco chip select is asserted: only then is an SPI exchange the
                            fake's (docs/crazyflie.md §4.1) */
static bool cs_fresh;    /* ... and no exchange happened since it went low */

/* The fake holds one transmitted frame; each exchange that may have started a transmission moves
 * it here, so two transmissions between the link task's polls are both kept. */
#define TX_SLOTS 2u
typedef struct {
  uint8_t frame[DW1000_BUS_FRAME_MAX];
  size_t len;
  uint64_t ticks;
} tx_slot_t;
static tx_slot_t tx_slots[TX_SLOTS];
static uint8_t tx_head, tx_count;

/* Call inside a critical section. */
static void ensure_init(void)
{
  if (!fake_ready) {
    fake_dw1000_init(&fake);
    fake_ready = true;
  }
}

bool __wrap_spiExchange(size_t length, const uint8_t *data_tx, uint8_t *data_rx)
{
  if (!cs_low) {
    return __real_spiExchange(length, data_tx, data_rx);
  }
  taskENTER_CRITICAL();
  ensure_init();
  bool before = fake_dw1000_irq(&fake);
  fake_dw1000_spi(&fake, data_tx, data_rx, length, cs_fresh);
  cs_fresh = false;
  tx_slot_t *slot = &tx_slots[(tx_head + tx_count) % TX_SLOTS];
  uint64_t ticks = 0;
  size_t n = fake_dw1000_take_tx(&fake, slot->frame, sizeof(slot->frame), &ticks);
  if (n != 0) {
    slot->len = n;
    slot->ticks = ticks;
    if (tx_count < TX_SLOTS) {
      tx_count++;
    } else {
      tx_head = (uint8_t)((tx_head + 1u) % TX_SLOTS); /* the oldest was overwritten */
      app_n.tx_lost++;
    }
  }
  bool rising = !before && fake_dw1000_irq(&fake);
  taskEXIT_CRITICAL();
  if (rising) {
    EXTI_GenerateSWInterrupt(LOCO_EXTI_LINE); /* e.g. TXFRS after a transmission */
  }
  return true;
}

void __wrap_digitalWrite(const deckPin_t pin, const uint32_t val)
{
  if (pin.id == LOCO_CS_PIN.id) {
    cs_low = val == LOW;
    cs_fresh = cs_low;
  }
  __real_digitalWrite(pin, val);
}

int __wrap_digitalRead(const deckPin_t pin)
{
  if (pin.id != LOCO_IRQ_PIN.id) {
    return __real_digitalRead(pin);
  }
  taskENTER_CRITICAL();
  ensure_init();
  bool level = fake_dw1000_irq(&fake);
  taskEXIT_CRITICAL();
  return level ? HIGH : LOW;
}

bool dw1000_bus_inject(const uint8_t *frame, size_t len, uint64_t rx_ticks)
{
  taskENTER_CRITICAL();
  ensure_init();
  bool before = fake_dw1000_irq(&fake);
  fake_dw1000_set_time(&fake, rx_ticks);
  bool ok = fake_dw1000_inject_rx(&fake, frame, len, rx_ticks);
  bool rising = ok && !before && fake_dw1000_irq(&fake);
  taskEXIT_CRITICAL();
  if (rising) {
    EXTI_GenerateSWInterrupt(LOCO_EXTI_LINE);
  }
  return ok;
}

void dw1000_bus_set_time(uint64_t sys_ticks)
{
  taskENTER_CRITICAL();
  ensure_init();
  fake_dw1000_set_time(&fake, sys_ticks);
  taskEXIT_CRITICAL();
}

size_t dw1000_bus_take_tx(uint8_t *out, size_t cap, uint64_t *tx_ticks)
{
  size_t n = 0;
  taskENTER_CRITICAL();
  if (tx_count > 0) {
    const tx_slot_t *slot = &tx_slots[tx_head];
    tx_head = (uint8_t)((tx_head + 1u) % TX_SLOTS);
    tx_count--;
    if (slot->len <= cap) {
      memcpy(out, slot->frame, slot->len);
      *tx_ticks = slot->ticks;
      n = slot->len;
    }
  }
  taskEXIT_CRITICAL();
  return n;
}
