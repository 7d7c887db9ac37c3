/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The fake DW1000 (firmware/crazyflie/dw1000/) under Bitcraze's Loco deck driver
 * (locodeck.c, libdw1000): the linker's --wrap=spiExchange,digitalRead,digitalWrite routes
 * locodeck.c's SPI transactions (while the Loco chip select DECK_GPIO_IO1 is low) and its IRQ-pin
 * reads to the one fake instance; every other deck's SPI traffic and pins pass through. A rising
 * fake IRQ raises the Loco EXTI line in software, so Bitcraze's own interrupt path runs
 * (EXTI callback -> uwbTask -> dwHandleInterrupt -> the TDoA algorithm; docs/crazyflie.md §3 and
 * §4.1). Calls into the fake are serialised with critical sections (each is a copy of at most one
 * frame).
 */
#ifndef DW1000_BUS_H
#define DW1000_BUS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* A received frame (no FCS) with its 40-bit RX stamp; SYS_TIME is set to rx_ticks first. false:
 * the fake refused it (receiver off or a frame still pending): retry later. */
bool dw1000_bus_inject(const uint8_t *frame, size_t len, uint64_t rx_ticks);
/* SYS_TIME (40-bit ticks) following the injected timeline between frames. */
void dw1000_bus_set_time(uint64_t sys_ticks);
#define DW1000_BUS_FRAME_MAX 125u /* a frame without its FCS */

/* The oldest frame the firmware transmitted and not yet taken (0: none; a frame longer than cap
 * is dropped), with its 40-bit TX stamp. Two are kept; a third overwrites the oldest (app_n.tx_lost). */
size_t dw1000_bus_take_tx(uint8_t *out, size_t cap, uint64_t *tx_ticks);

#endif
