/* SPDX-License-Identifier: GPL-3.0-or-later */
/* A PLANT_STATE link message (firmware/LINK_FRAMES.md §4, firmware/link) as the synthesiser's body
 * state: what cf-sitl and the Crazyflie app both do with one (header only, so that firmware/imu
 * itself does not depend on firmware/link). */
#ifndef IMU_LINK_H
#define IMU_LINK_H

#include <string.h>

#include "imu_synth.h"
#include "linkframe.h"

/* The body state of PLANT_STATE message m, at DUT time t_us (the caller's choice: real time takes a
 * state on arrival, lockstep at its window offset). */
static inline void imu_body_from_link(imu_body_t *b, const link_msg_t *m, uint64_t t_us)
{
  b->t_us = t_us;
  memcpy(b->pos, m->pos, sizeof(b->pos));
  memcpy(b->vel, m->vel, sizeof(b->vel));
  memcpy(b->acc, m->acc, sizeof(b->acc));
  memcpy(b->q, m->q, sizeof(b->q));
  memcpy(b->omega, m->omega, sizeof(b->omega));
}

#endif
