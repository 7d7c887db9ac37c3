/* SPDX-License-Identifier: GPL-3.0-or-later */
/* host_platform.h. Each function stands in for the tree's module named above it; none of them
 * touches hardware. */
#define _POSIX_C_SOURCE 200809L

#include "host_platform.h"

#include <stdbool.h>
#include <stddef.h>
#include <time.h>

#include "FreeRTOS.h"
#include "task.h"

#include "configblock.h"
#include "crtp_localization_service.h"
#include "deck_core.h"
#include "ledseq.h"
#include "platform.h"
#include "position_controller.h"
#include "stm32fxxx.h"
#include "storage.h"
#include "syslink.h"
#include "system.h"
#include "usec_time.h"

/* Declared without a prototype in the tree's headers. */
const char *platformConfigGetDeviceTypeName(void);
bool deckGetRequiredKalmanEstimatorAttitudeReversionOff(void);
void positionControllerResetAllfilters(void);

#define RADIO_ADDRESS_BASE 0xE7E7E7E700ull

static uint64_t start_ns;
static uint8_t radio;
static volatile bool started;

host_scb_t host_scb; /* ICSR 0: never in an interrupt */

static uint64_t monotonic_ns(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

void host_platform_init(uint8_t radio_id)
{
  start_ns = monotonic_ns();
  radio = radio_id;
}

void host_platform_started(void)
{
  started = true;
}

/* The POSIX port's idle task spins (a whole core) while no task is ready; as FreeRTOS's own POSIX
 * demo does, it sleeps instead, here a fraction of a tick: the next tick's signal, or any task
 * made ready, ends the sleep (configIDLE_SHOULD_YIELD: the hook runs only when no other
 * idle-priority task, such as platformservice.c's, is ready). */
#define IDLE_SLEEP_NS 500000L
void vApplicationIdleHook(void);
void vApplicationIdleHook(void)
{
  const struct timespec ts = {0, IDLE_SLEEP_NS};
  nanosleep(&ts, NULL);
}

/* usec_time.c: microseconds since start (the Crazyflie's TIM7 count). */
void usecTimerInit(void) {}
uint64_t usecTimestamp(void)
{
  return (monotonic_ns() - start_ns) / 1000u;
}

/* configblock.c: the radio address whose low byte is the DUT's radio id (the app's link and core
 * take their id from it, link_task.c). */
uint64_t configblockGetRadioAddress(void)
{
  return RADIO_ADDRESS_BASE | radio;
}

/* system.c: the start-up self-test, which needs the real IMU (docs/crazyflie.md §1.5), has no host
 * equivalent; tasks start once host_app.c has run every init. */
void systemWaitStart(void)
{
  while (!started) {
    vTaskDelay(M2T(1));
  }
}

/* storage.c (the EEPROM key-value store): empty, and nothing is persisted (param_logic.c's
 * persistent params). */
bool storageStore(const char *key, const void *buffer, size_t length)
{
  (void)key;
  (void)buffer;
  (void)length;
  return false;
}

size_t storageFetch(const char *key, void *buffer, size_t length)
{
  (void)key;
  (void)buffer;
  (void)length;
  return 0;
}

bool storageDelete(const char *key)
{
  (void)key;
  return false;
}

bool storageForeach(const char *prefix, storageFunc_t func)
{
  (void)prefix;
  (void)func;
  return true;
}

/* ledseq.c: no LEDs (platformservice.c's user notification). */
ledseqContext_t seq_user_notification_success;
ledseqContext_t seq_user_notification_fail;
bool ledseqRun(ledseqContext_t *context)
{
  (void)context;
  return true;
}

/* syslink.c: no nRF51 (platformservice.c's power-off and radio commands go nowhere). */
int syslinkSendPacket(SyslinkPacket *slp)
{
  (void)slp;
  return 0;
}

/* platform.c: the device type the platform service reports. */
const char *platformConfigGetDeviceTypeName(void)
{
  return "CF2.1 host (cf-hostapp)";
}

/* crtp_localization_service.c: TWR ranges go nowhere (the TDoA3 tag sends none). */
void locSrvSendRangeFloat(uint8_t id, float range)
{
  (void)id;
  (void)range;
}

/* deck.c: the Loco deck, the only deck, does not ask for the attitude reversion to be off. */
bool deckGetRequiredKalmanEstimatorAttitudeReversionOff(void)
{
  return false;
}

/* position_controller_pid.c: no controller runs on the host (crtp_commander_rpyt.c resets it). */
void positionControllerResetAllPID(float xActual, float yActual, float zActual)
{
  (void)xActual;
  (void)yActual;
  (void)zActual;
}

void positionControllerResetAllfilters(void) {}
