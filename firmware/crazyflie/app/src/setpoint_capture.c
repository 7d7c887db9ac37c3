/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "setpoint_capture.h"

#include <string.h>

#include "FreeRTOS.h"
#include "task.h"

#include "commander.h"
#include "usec_time.h"

#include "app_counters.h"

/* The status a setpoint that does not come from the core carries (the core's
 * fc_setpoint_status_t values: 0 leader for a position, 1 full for a velocity). */
#define STATUS_POSITION 0u
#define STATUS_VELOCITY 1u

void __real_commanderSetSetpoint(setpoint_t *setpoint, int priority);
void __wrap_commanderSetSetpoint(setpoint_t *setpoint, int priority);

static link_setpoint_t latest; /* sp_seq 0: none yet */

/* The record of sp without its number and time; false for a mode the bench does not model. */
static bool to_record(const setpoint_t *sp, uint8_t status, link_setpoint_t *out)
{
  memset(out, 0, sizeof(*out));
  out->status = status;
  if (sp->mode.x == modeVelocity && sp->mode.y == modeVelocity && !sp->velocity_body) {
    out->kind = LINK_SP_VELOCITY;
    out->v[0] = sp->velocity.x;
    out->v[1] = sp->velocity.y;
    if (sp->mode.z == modeAbs) {
      out->flags = LINK_SP_FLAG_Z_HOLD;
      out->z_hold = sp->position.z;
    } else {
      out->v[2] = sp->velocity.z;
    }
    return true;
  }
  if (sp->mode.x == modeAbs && sp->mode.y == modeAbs && sp->mode.z == modeAbs) {
    out->kind = LINK_SP_POSITION;
    out->v[0] = sp->position.x;
    out->v[1] = sp->position.y;
    out->v[2] = sp->position.z;
    return true;
  }
  return false;
}

static bool same_values(const link_setpoint_t *a, const link_setpoint_t *b)
{
  return a->kind == b->kind && a->flags == b->flags && a->v[0] == b->v[0] && a->v[1] == b->v[1] &&
         a->v[2] == b->v[2] && a->z_hold == b->z_hold;
}

static void capture(const setpoint_t *sp, bool from_core, uint8_t status, uint64_t t_us)
{
  link_setpoint_t rec;
  if (!to_record(sp, status, &rec)) {
    app_n.sp_other++;
    return;
  }
  if (!from_core) {
    rec.status = rec.kind == LINK_SP_POSITION ? STATUS_POSITION : STATUS_VELOCITY;
  }
  taskENTER_CRITICAL();
  if (from_core || latest.sp_seq == 0 || !same_values(&rec, &latest)) {
    rec.sp_seq = latest.sp_seq + 1u;
    rec.t_us = t_us;
    latest = rec;
    app_n.sp_captured++;
  }
  taskEXIT_CRITICAL();
}

/* The commander takes a setpoint only at or above its active priority (commander.c;
 * docs/crtp_cflib.md §9). */
void __wrap_commanderSetSetpoint(setpoint_t *setpoint, int priority)
{
  bool taken = priority >= commanderGetActivePriority();
  __real_commanderSetSetpoint(setpoint, priority);
  if (taken) {
    capture(setpoint, false, 0, usecTimestamp());
  }
}

void setpoint_capture_issue(setpoint_t *sp, int priority, uint8_t status, uint64_t t_us)
{
  bool taken = priority >= commanderGetActivePriority();
  __real_commanderSetSetpoint(sp, priority);
  if (taken) {
    capture(sp, true, status, t_us);
  }
}

bool setpoint_capture_latest(link_setpoint_t *out)
{
  taskENTER_CRITICAL();
  *out = latest;
  taskEXIT_CRITICAL();
  return out->sp_seq != 0;
}
