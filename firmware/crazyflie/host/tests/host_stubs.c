/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The platform functions Bitcraze's Loco path calls from modules test_loco_host does not build
 * (cf-hostapp builds the real log.c and has its own platform shim, host_platform.c). */
#include "FreeRTOS.h"
#include "configblock.h"
#include "crtp_localization_service.h"
#include "log.h"
#include "mem.h"
#include "system.h"

/* system.c: the self-test passed long ago (docs/crazyflie.md §1.5). */
void systemWaitStart(void) {}

/* mem.c, log.c: nothing reads the deck's memory; the estimate the TDoA3 tag would transmit in
 * hybrid mode is 0. crtp_localization_service.c: TWR ranges go nowhere. */
void memoryRegisterHandler(const MemoryHandlerDef_t *handlerDef) { (void)handlerDef; }
logVarId_t logGetVarId(const char *group, const char *name)
{
  (void)group;
  (void)name;
  return 0;
}
float logGetFloat(logVarId_t varid)
{
  (void)varid;
  return 0.0f;
}

/* configblock.c: the default radio address (lpsTwrTag.c takes its tag address from it). */
uint64_t configblockGetRadioAddress(void)
{
  return 0xE7E7E7E7E7ull;
}

void locSrvSendRangeFloat(uint8_t id, float range)
{
  (void)id;
  (void)range;
}

