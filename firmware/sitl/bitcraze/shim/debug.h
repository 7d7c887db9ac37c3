/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Host shim for crazyflie-firmware's debug.h (src/utils/interface/debug.h, which pulls in the
 * console and the radio link): DEBUG_PRINT does nothing in cf-sitl. */
#ifndef SITL_BITCRAZE_DEBUG_H
#define SITL_BITCRAZE_DEBUG_H

#define DEBUG_PRINT(fmt, ...) do { } while (0)
#define DEBUG_PRINT_OS(fmt, ...) do { } while (0)

#endif
