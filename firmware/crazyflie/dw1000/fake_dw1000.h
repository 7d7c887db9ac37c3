/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Fake DW1000 register model (firmware/crazyflie/dw1000/): answers libdw1000's SPI transactions
 * from a register file so Bitcraze's locodeck driver handles injected frames as receptions.
 *
 * PROVISIONAL: written by the on-board app's branch with exactly the agreed declarations so the
 * app builds before the register model lands; the model's own header replaces this file (the
 * struct layout below is a placeholder of about 1.5 KB).
 */
#ifndef FAKE_DW1000_H
#define FAKE_DW1000_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define FAKE_DW1000_STORAGE_WORDS 192u

typedef struct fake_dw1000 fake_dw1000_t; /* defined here, statically allocated by the caller */
struct fake_dw1000 {
  uint64_t storage[FAKE_DW1000_STORAGE_WORDS];
};

void fake_dw1000_init(fake_dw1000_t *d);
/* One spiExchange while the Loco CS is low. */
void fake_dw1000_spi(fake_dw1000_t *d, const uint8_t *tx, uint8_t *rx, size_t len, bool cs_asserted_at_start);
/* false: receiver off or a frame pending (counted). */
bool fake_dw1000_inject_rx(fake_dw1000_t *d, const uint8_t *frame, size_t len, uint64_t rx_ticks);
/* SYS_TIME follows the injected timeline. */
void fake_dw1000_set_time(fake_dw1000_t *d, uint64_t sys_ticks);
/* IRQ pin level. */
bool fake_dw1000_irq(const fake_dw1000_t *d);
/* 0: nothing sent. */
size_t fake_dw1000_take_tx(fake_dw1000_t *d, uint8_t *out, size_t cap, uint64_t *tx_ticks);

#endif
