/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The Crazyflie's default TDoA outlier filter, "integrator" (docs/lps_tdoa3.md §4.2):
 *  - a sample with distance_diff^2 >= |p0 - p1|^2 is physically impossible and dropped without
 *    touching the integrator or its timestamp;
 *  - otherwise dt = min(now - last, 30) ms; |error| < 2 std_dev raises the integrator by dt (max
 *    300), any other error lowers it by dt (min 0);
 *  - open: every sample passes; the filter closes once the integrator is > 270;
 *  - closed: a sample passes only if |error| < 2.5 std_dev; it reopens when the integrator is < 30;
 *  - it starts open (integrator 0, last update 0 ms) after a reset.
 */
#ifndef UWB_OUTLIER_FILTER_H
#define UWB_OUTLIER_FILTER_H

#include <stdbool.h>
#include <stdint.h>

#include "tdoa_meas.h"

typedef struct {
  float integrator;     /* 0..300, ms of recent good samples */
  bool open;
  uint32_t latest_ms;   /* time of the last sample that reached the integrator */
} uwb_outlier_filter_t;

void uwb_outlier_filter_reset(uwb_outlier_filter_t *f);

/* error = measured - predicted distance difference. True if the sample may be used. */
bool uwb_outlier_filter_validate(uwb_outlier_filter_t *f, const uwb_tdoa_meas_t *m, float error,
                                 uint32_t now_ms);

#endif
