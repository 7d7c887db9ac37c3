/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * What the link task asks of the way the app is built (src/Kbuild picks one):
 *   glue_core.c  the project's firmware/core (AFC, RAL, P2P) on stock firmware;
 *   glue_fork.c  a fork's own formation code in its Loco event handler: nothing to add.
 * All calls come from the link task.
 */
#ifndef APP_GLUE_H
#define APP_GLUE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Link capabilities this way adds (LINK_CAP_*) to UWB_RX, TX_MIRROR and SETPOINT. */
uint16_t app_glue_caps(void);
void app_glue_init(uint8_t radio_id);
/* A UWB radio event: frame was just handed to the fake DW1000 at DUT time now_us (Bitcraze's
 * uwbTask handles it after this returns). */
void app_glue_uwb_event(const uint8_t *frame, size_t len, uint64_t now_us);
/* The DUT's own P2P frame due after an event at now_us, or 0; the link sends it upstream as
 * UWB_TX (stock firmware has no TX path for it: its TDoA3 tag never transmits, docs/crazyflie.md
 * §4.3). */
size_t app_glue_p2p_tx(uint64_t now_us, uint8_t *buf, size_t cap);
/* A formation table; false: this way has none (the link reports it). */
bool app_glue_table(const uint8_t *blob, size_t len, int8_t *status);
/* The bench's true state (IDEAL_POS); false: ignored by this way. */
bool app_glue_ideal(const float pos[3], const float vel[3], uint64_t now_us);

#endif
