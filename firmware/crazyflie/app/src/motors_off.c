/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The motors never start (the bench drone sits on the desk, propellers off).
 *
 * How: the linker's --wrap replaces every call from outside motors.c to the motor entry points
 * that can drive a PWM output (the stabilizer's power distribution, health.c's propeller and
 * battery tests, the fault handlers, bigquad.c) with the functions below, which never call the
 * real ones:
 *   motorsSetRatio  swallowed (counted in hil.motorCalls): no compare register is ever written, so
 *                   not even the motorPowerSet.* params' override inside it can run;
 *   motorsBeep      swallowed (health.c's sound test);
 *   motorsTest      the start-up spin of each motor (stabilizerTest, bigquad) is skipped and reported
 *                   as passed;
 *   motorsStop      nothing to stop (fault handlers, stabilizer, health.c).
 * The only write left is inside motors.c itself: motorsInit -> motorsStop -> motorsSetRatio with
 * powerDistributionStopRatio() = 0 at boot, before any param can be set. The timers keep the
 * compare value 0 that motorsInit gives them. tests/firmware/test_cf_app.py disassembles both cf2
 * images and checks that no call outside those two reaches a real motor entry point.
 * Brushless (DSHOT) outputs are not covered: the Crazyflie 2.x is brushed.
 */
#include <stdbool.h>
#include <stdint.h>

#include "app_counters.h"

void __wrap_motorsSetRatio(uint32_t id, uint16_t ithrust);
void __wrap_motorsBeep(int id, bool enable, uint16_t frequency, uint16_t ratio);
bool __wrap_motorsTest(void);
void __wrap_motorsStop(void);

void __wrap_motorsSetRatio(uint32_t id, uint16_t ithrust)
{
  (void)id;
  (void)ithrust;
  app_n.motor_calls++;
}

void __wrap_motorsBeep(int id, bool enable, uint16_t frequency, uint16_t ratio)
{
  (void)id;
  (void)enable;
  (void)frequency;
  (void)ratio;
}

bool __wrap_motorsTest(void)
{
  return true;
}

void __wrap_motorsStop(void)
{
}
