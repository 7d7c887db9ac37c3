/* SPDX-License-Identifier: GPL-3.0-or-later */
/* estimator_complementary.c and position_estimator_altitude.c include the STM32 device header
 * for nothing they use on the host: the shim's stm32fxxx.h stands in for it. */
#include "stm32fxxx.h"
