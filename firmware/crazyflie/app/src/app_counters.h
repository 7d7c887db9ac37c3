/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The app's counters, logged as group `hil` (link_task.c). Written by the app's own code only;
 * 32-bit stores are atomic on the Cortex-M4, so the log task reads them without a lock. */
#ifndef APP_COUNTERS_H
#define APP_COUNTERS_H

#include <stdint.h>

typedef struct {
  uint32_t overflows;      /* appchannelHasOverflowOccurred(): the app channel's 10-slot queue
                              dropped packets (docs/crazyflie.md §2) */
  uint32_t link_errors;    /* ERROR frames sent (overflows included) */
  uint32_t injected;       /* frames handed to the fake DW1000 */
  uint32_t inject_waits;   /* injection attempts refused by the fake (receiver off or a frame pending), retried */
  uint32_t queue_full;     /* frames dropped because the app's injection FIFO was full */
  uint32_t up_dropped;     /* upstream packets the CRTP TX queue refused */
  uint32_t tx_up;          /* UWB frames the firmware transmitted, sent upstream (or counted without TX_MIRROR) */
  uint32_t tx_lost;        /* transmitted frames overwritten in the fake DW1000 bus before the link took them */
  uint32_t tx_bad;         /* transmitted frames outside 22..125 bytes, not mirrored */
  uint32_t sp_captured;    /* setpoint changes captured */
  uint32_t sp_other;       /* commander setpoints neither velocity nor position (not captured) */
  uint32_t motor_calls;    /* motor writes swallowed by motors_off.c */
  uint32_t ignored;        /* link messages this way does not support (fork: TABLE, IDEAL_POS) */
  uint32_t stalls;         /* one-off stalls of the link task asked for with the param hil.stallMs */
  uint32_t sensors_stack_free; /* uxTaskGetStackHighWaterMark of Bitcraze's sensors task (words), taken
                                  by imu_wrap.c every 1024 synthesised samples; 0 before the first */
} app_counters_t;

extern app_counters_t app_n;

#endif
