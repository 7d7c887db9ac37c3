/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The platform under the host app (host_platform.c): what crazyflie-firmware's hardware modules
 * (usec_time.c, configblock.c, system.c, storage.c, ledseq.c, syslink.c, platform.c, the motors'
 * supervisor) provide on a Crazyflie, reduced to what the code the host app runs calls. */
#ifndef HOST_PLATFORM_H
#define HOST_PLATFORM_H

#include <stdint.h>

/* Before any task: DUT time 0 (usecTimestamp) and the radio address 0xE7E7E7E7<radio_id>. */
void host_platform_init(uint8_t radio_id);
/* systemStart(): tasks waiting in systemWaitStart() run from now on. */
void host_platform_started(void);

#endif
