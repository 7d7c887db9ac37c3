/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Setpoint capture: the linker's --wrap=commanderSetSetpoint sees every setpoint handed to the
 * commander from outside commander.c (a fork's formation code, CRTP setpoints, the high-level
 * commander's through stabilizer.c, the core glue) and keeps the latest one the commander took (its
 * priority at or above the active one) that is a velocity or position setpoint, as a link SETPOINT
 * record (firmware/LINK_FRAMES.md §5), numbered 1, 2, ... on every change, stamped with
 * usecTimestamp(). Setpoints of other modes (attitude, rates) are counted (app_n.sp_other) and not
 * captured. A setpoint that times out in the commander (its watchdog) is not reported.
 */
#ifndef SETPOINT_CAPTURE_H
#define SETPOINT_CAPTURE_H

#include <stdbool.h>
#include <stdint.h>

#include "stabilizer_types.h"

#include "linkframe.h"

/* The latest captured setpoint; false while none was captured. */
bool setpoint_capture_latest(link_setpoint_t *out);
/* Hands sp to the commander (as commanderSetSetpoint) and captures it with the core's status,
 * issued at t_us: a new record even when the values did not change. */
void setpoint_capture_issue(setpoint_t *sp, int priority, uint8_t status, uint64_t t_us);

#endif
