/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Tag-side clock correction of one anchor (docs/lps_tdoa3.md §4 step 4): the ratio "tag ticks per
 * anchor tick", estimated from consecutive packets of that anchor.
 *
 *  - candidate = trunc32(rx_new - rx_old) / trunc32(tx_new - tx_old), or -1 if the denominator is 0;
 *  - |candidate - cc| < 3e-8 (0.03 ppm): cc <- 0.1 cc + 0.9 candidate, bucket + 1 (max 4), the
 *    sample is reliable;
 *  - otherwise a non-empty bucket is decremented and the sample rejected;
 *  - otherwise (empty bucket) cc <- candidate if 1 - 2e-5 < candidate < 1 + 2e-5 (not reliable).
 * A fresh anchor therefore needs three packets before its first reliable sample.
 */
#ifndef UWB_CLOCK_CORRECTION_H
#define UWB_CLOCK_CORRECTION_H

#include <stdbool.h>
#include <stdint.h>

#define UWB_TS_MASK32 0xFFFFFFFFull /* on-air stamps and every engine difference are 32-bit */

typedef struct {
  double cc;      /* current correction, 0 until the first in-spec candidate */
  uint8_t bucket; /* leaky bucket of recently accepted samples, 0..4 */
} uwb_clock_correction_t;

/* trunc32(new_ref - old_ref) / trunc32(new_x - old_x): ticks of the reference clock per tick of
 * clock x, or -1 when the x interval is 0. */
double uwb_cc_candidate(uint64_t new_ref, uint64_t old_ref, uint64_t new_x, uint64_t old_x);

/* Feed one candidate; true if it was a reliable (gate-accepted, filtered) sample. */
bool uwb_cc_update(uwb_clock_correction_t *c, double candidate);

#endif
