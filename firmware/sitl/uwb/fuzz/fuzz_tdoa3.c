/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * libFuzzer target for the UWB stack: arbitrary bytes are cut into receptions, each decoded and,
 * when it decodes, run through the tag's receive path on Bitcraze's TDoA engine (both matching
 * algorithms) into Bitcraze's Kalman estimator as cf-sitl runs it (one round per reception).
 *
 * Input layout, repeated until the data runs out: [len u8][dt_ms u8][rx_step u32 LE][len bytes of
 * frame]. now_ms advances by dt_ms and the tag's 40-bit RX stamp by rx_step, so the engine sees
 * time going forward with arbitrary gaps, 32-bit and 40-bit wraps included. The engines and the
 * estimator start fresh for every input. Any crash, sanitizer report or failed Bitcraze ASSERT is
 * a finding. A non-finite estimator state is not: kalman_core has no guard against an absurd but
 * finite anchor position (an LPP coordinate of 1e37 m overflows the distances to inf and the state
 * to NaN, and kalmanSupervisorIsStateWithinBounds does not catch NaN), on the Crazyflie as here;
 * cf-sitl's core refuses such an estimate (fc_set_own_estimate).
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "kalman_task.h"
#include "tdoa3_decode.h"
#include "tdoa3_tag.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define RECORD_HEADER 6u

static void feed_estimator(void *ctx, const tdoaMeasurement_t *m) {
  measurement_t q = {.type = MeasurementTypeTDOA};
  q.data.tdoa = *m;
  (void)kt_enqueue(ctx, &q);
}


int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  static uwb_tag_t tags[2];
  static kt_t kalman;
  uwb_tag_init(&tags[0], 0, TdoaEngineMatchingAlgorithmRandom);
  uwb_tag_init(&tags[1], 0, TdoaEngineMatchingAlgorithmYoungest);
  kt_init(&kalman, 0, true);
  kalman.params.initialX = kalman.params.initialY = kalman.params.initialZ = 1.0f;
  kt_reset(&kalman, 0);

  uint32_t now_ms = 0;
  uint64_t rx = 0;
  size_t at = 0;
  while (size - at >= RECORD_HEADER) {
    const size_t len = data[at];
    now_ms += data[at + 1u];
    rx += (uint64_t)data[at + 2u] | ((uint64_t)data[at + 3u] << 8) | ((uint64_t)data[at + 4u] << 16) |
          ((uint64_t)data[at + 5u] << 24);
    at += RECORD_HEADER;
    const size_t take = len < size - at ? len : size - at;
    /* A heap copy of exactly the frame, so that any read past its end is caught. */
    uint8_t *frame = malloc(take > 0u ? take : 1u);
    if (frame == NULL) {
      return 0;
    }
    memcpy(frame, &data[at], take);
    at += take;
    uwb_tdoa3_t pkt;
    if (uwb_tdoa3_decode(frame, take, &pkt) == UWB_TDOA3_OK) {
      for (int e = 0; e < 2; e++) {
        uwb_tag_process(&tags[e], &pkt, rx, now_ms, feed_estimator, &kalman);
      }
    }
    free(frame);
    kt_round(&kalman, now_ms);
  }
  return 0;
}
