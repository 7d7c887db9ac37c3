/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The host shim under Bitcraze's Loco deck driver: the deck SPI, GPIO and EXTI functions
 * locodeck.c calls, answered by the fake DW1000 (firmware/crazyflie/dw1000/fake_dw1000.h), and
 * the few platform functions the Loco path needs from modules this build leaves out. */
#ifndef HOST_DECK_H
#define HOST_DECK_H

#include "fake_dw1000.h"

/* The chip under the deck's chip select (DECK_GPIO_IO1) and IRQ pin (DECK_GPIO_RX1). Access it
 * from tasks only inside taskENTER_CRITICAL / taskEXIT_CRITICAL: uwbTask may preempt. */
extern fake_dw1000_t host_dw1000;

/* locodeck.c's interrupt handler (not in its header; docs/crazyflie.md §3). */
void EXTI11_Callback(void);

/* The EXTI line's edge detector: calls EXTI11_Callback when the chip's IRQ pin has risen since
 * the last look. The shim looks after every SPI exchange (a transmission raises TXFRS); whoever
 * injects a frame calls it after fake_dw1000_inject_rx. From tasks, outside critical sections. */
void host_deck_poll_irq(void);

#endif
