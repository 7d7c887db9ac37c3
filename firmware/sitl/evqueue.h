/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Injected events waiting for their time (lockstep): UWB frames at their RX time, ideal
 * positions and body states at their sample time, kept in time order (equal times in arrival order). Static
 * storage: a full queue refuses the event, the caller reports QUEUE_FULL. */
#ifndef SITL_EVQUEUE_H
#define SITL_EVQUEUE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "imu_synth.h"
#include "linkframe.h"

#define SITL_EVQ_CAP 512u

typedef enum { SITL_EV_UWB = 1, SITL_EV_IDEAL = 2, SITL_EV_BODY = 3 } sitl_ev_kind_t;

typedef struct {
  uint64_t t_us;
  sitl_ev_kind_t kind;
  uint64_t rx_ticks;              /* UWB */
  uint8_t len;                    /* UWB */
  uint8_t frame[LINK_FRAME_MAX];  /* UWB */
  float pos[3], vel[3];           /* IDEAL */
  imu_body_t body;                /* BODY */
} sitl_event_t;

typedef struct {
  size_t head, count;             /* ring buffer of indices, sorted by t_us */
  sitl_event_t ev[SITL_EVQ_CAP];
} sitl_evq_t;

void sitl_evq_init(sitl_evq_t *q);
/* false if the queue is full. */
bool sitl_evq_push(sitl_evq_t *q, const sitl_event_t *e);
/* The earliest event, or NULL. */
const sitl_event_t *sitl_evq_peek(const sitl_evq_t *q);
void sitl_evq_pop(sitl_evq_t *q);

#endif
