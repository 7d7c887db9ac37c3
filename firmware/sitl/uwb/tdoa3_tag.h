/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The TDoA3 tag's receive path (crazyflie-firmware src/deck/drivers/src/lpsTdoa3Tag.c, rxcallback
 * and sendTdoaToEstimatorCallback) around Bitcraze's own TDoA engine (tdoaEngine.c, tdoaStorage.c,
 * tdoaStats.c, clockCorrectionEngine.c, compiled from the pinned tree: firmware/sitl/bitcraze/).
 *
 * lpsTdoa3Tag.c itself is not compiled: its receive path is static functions that read the frame
 * from the DW1000 driver and walk the packet without bounds checks. Here the packet comes from
 * tdoa3_decode (bounds-checked, docs/lps_tdoa3.md §1) and uwb_tag_process repeats rxcallback's
 * steps in its order, on Bitcraze's functions:
 *   1. stRx (packetsReceived) counts the frame;
 *   2. tdoaEngineGetAnchorCtxForPacketProcessing: An's slot (stHit / stMiss);
 *   3. updateRemoteData: every remote entry's RX stamp (when non-zero) and ToF (when hasDistance
 *      and non-zero) into An's slot; tdoaEngine.tof for logId / logOthrId;
 *   4. tdoaEngineProcessPacketFiltered (clock correction, matching, TDoA; no excluded id);
 *   5. tdoaStorageSetRxTxData with the 7-bit seq, then the LPP anchor position if present.
 * A measurement leaves with std_dev (the tdoa3.stddev param) instead of the engine's default, as
 * sendTdoaToEstimatorCallback does. uwb_tag_on_event is the tag's onEvent statistics step
 * (tdoaStatsUpdate: logId / logOthrId take effect at most every 500 ms).
 *
 * Bitcraze's engine hands measurements to a callback without a context pointer; the context of
 * the packet being processed is held in a file-static during uwb_tag_process (not reentrant).
 */
#ifndef UWB_TDOA3_TAG_H
#define UWB_TDOA3_TAG_H

#include <stdint.h>

#include "tdoa3_decode.h"
#include "tdoaEngine.h"

#define UWB_DW_TICK_HZ (499.2e6 * 128.0)   /* LOCODECK_TS_FREQ (locodeck.h), 63.8976 GHz */
#define UWB_TS_MASK40 0xFFFFFFFFFFull      /* the DW1000 counter is 40 bits */

/* Measurement sink; m is valid only during the call. */
typedef void (*uwb_tag_cb)(void *ctx, const tdoaMeasurement_t *m);

typedef struct {
  tdoaEngineState_t engine;  /* Bitcraze's engine state (stats: the tdoaEngine log group) */
  float std_dev;             /* tdoa3.stddev, default TDOA_ENGINE_MEASUREMENT_NOISE_STD */
} uwb_tag_t;

/* tdoaEngineInit at now_ms with LOCODECK_TS_FREQ and the matching algorithm (lpsTdoa3Tag's
 * Initialize: Random). */
void uwb_tag_init(uwb_tag_t *t, uint32_t now_ms, tdoaEngineMatchingAlgorithm_t algo);

/* One decoded TDoA3 packet received at the tag's 40-bit stamp rx_ticks40 at time now_ms. cb (may
 * be NULL) gets the measurement, if any, before the function returns. */
void uwb_tag_process(uwb_tag_t *t, const uwb_tdoa3_t *pkt, uint64_t rx_ticks40, uint32_t now_ms,
                     uwb_tag_cb cb, void *ctx);

/* A received frame that is not a decodable TDoA3 packet: stRx counts every frame (P2P included,
 * docs/lps_tdoa3.md §6.2). */
void uwb_tag_count_rx(uwb_tag_t *t);

/* The end of a radio event at now_ms (lpsTdoa3Tag's onEvent: tdoaStatsUpdate). */
void uwb_tag_on_event(uwb_tag_t *t, uint32_t now_ms);

#endif
