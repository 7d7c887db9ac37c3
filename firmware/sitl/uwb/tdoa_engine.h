/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Tag-side TDoA engine (docs/lps_tdoa3.md §4), the behaviour of the Crazyflie's tdoaEngine /
 * tdoaStorage / clockCorrectionEngine / lpsTdoa3Tag receive path, written from the facts.
 *
 * For each decoded TDoA3 packet from anchor An, uwb_tdoa_engine_process:
 *  1. counts stRx;
 *  2. finds or creates An's slot (stHit / stMiss; see tdoa_storage.h for the 16-slot rules);
 *  3. stores An's remote entries: RX stamp + seq when the RX stamp is non-zero, ToF when
 *     hasDistance is set and the ToF is non-zero;
 *  4. updates An's clock correction from the previous rx/tx of An (when both are non-zero);
 *     only a reliable sample continues (stTime; stCc and stats.cc for the anchor stats.log_id);
 *  5. when cc > 0, picks Ar among An's valid remote entries: the seq An reports for Ar must equal
 *     the seq of the last packet the tag stored from Ar, and An must hold a valid non-zero ToF for
 *     Ar. Looking a candidate up creates a slot for it if it has none (and such a fresh slot never
 *     matches). UWB_MATCH_RANDOM walks the list from an 8-bit offset incremented on every call and
 *     takes the first match; UWB_MATCH_YOUNGEST takes the match whose slot was updated most
 *     recently (strictly after 0 ms). A match counts stFound;
 *  6. calcTDoA: delta = tof + trunc32(tx_An - rx_Ar^An) (An ticks),
 *     tdoa = trunc32(rx_An^T - rx_Ar^T) - cc * delta (T ticks), truncated toward zero to whole
 *     ticks (the tag holds it in an int64), distance_diff = c * tdoa / F;
 *  7. when both anchors have a fresh position (2 s), calls cb with the measurement (stEst);
 *     stats.tdoa is updated for the pair (stats.log_id, stats.log_other_id);
 *  8. stores An's rx (40-bit), tx, seq and last update time, then its LPP position if present.
 *
 * The tag's newer optional checks (pair-geometry ratio and remote-RX age) are not part of the
 * facts above and are not implemented. Time is passed in (now_ms, the tag's ms tick); all state
 * is in the struct; no allocation.
 */
#ifndef UWB_TDOA_ENGINE_H
#define UWB_TDOA_ENGINE_H

#include <stdint.h>

#include "tdoa3_decode.h"
#include "tdoa_meas.h"
#include "tdoa_storage.h"

#define UWB_TS_MASK40 0xFFFFFFFFFFull       /* the DW1000 counter is 40 bits */
#define UWB_DW_TICK_HZ (499.2e6 * 128.0)    /* LOCODECK_TS_FREQ, 63.8976 GHz */
#define UWB_SPEED_OF_LIGHT 299792458.0
#define UWB_TDOA_DEFAULT_STD_DEV 0.15f      /* TDOA_ENGINE_MEASUREMENT_NOISE_STD, tdoa3.stddev */

typedef enum {
  UWB_MATCH_NONE = 0,     /* tdoaEngine.matchAlgo 0: no measurements */
  UWB_MATCH_RANDOM = 1,   /* tdoaEngine.matchAlgo 1, the TDoA3 default */
  UWB_MATCH_YOUNGEST = 2, /* tdoaEngine.matchAlgo 2, the TDoA2 default */
} uwb_match_algo_t;

/* Counts (not rates: the caller derives rates, e.g. over 500 ms as statsCntRateLogger does) and
 * the per-anchor log values of the tdoaEngine log group. */
typedef struct {
  uint32_t stRx;          /* packets passed to process (plus uwb_tdoa_engine_count_rx calls) */
  uint32_t stEst;         /* measurements sent to the estimator */
  uint32_t stTime;        /* reliable clock-correction samples */
  uint32_t stFound;       /* Ar matches */
  uint32_t stCc;          /* reliable clock-correction samples of anchor log_id */
  uint32_t stHit;         /* packets whose anchor already had a slot */
  uint32_t stMiss;        /* packets whose anchor needed a new slot */
  uint8_t log_id;         /* tdoaEngine.logId, default 0 */
  uint8_t log_other_id;   /* tdoaEngine.logOthrId, default 1 */
  float cc;               /* tdoaEngine.cc: clock correction of log_id */
  uint16_t tof;           /* tdoaEngine.tof: ToF log_id <-> log_other_id reported by log_id */
  float tdoa;             /* tdoaEngine.tdoa: d(T, log_other_id) - d(T, log_id) */
} uwb_tdoa_stats_t;

typedef struct {
  uwb_tdoa_storage_t storage;
  uwb_tdoa_stats_t stats;
  uwb_match_algo_t algo;
  uint8_t match_offset;   /* UWB_MATCH_RANDOM walk offset (8-bit, wraps) */
  float std_dev;          /* std_dev put in every measurement (tdoa3.stddev), default 0.15 m */
} uwb_tdoa_engine_t;

/* Measurement sink; m is valid only during the call. */
typedef void (*uwb_tdoa_cb)(void *ctx, const uwb_tdoa_meas_t *m);

void uwb_tdoa_engine_init(uwb_tdoa_engine_t *e, uwb_match_algo_t algo);

/* Process one TDoA3 packet received at the tag's 40-bit stamp rx_ticks40 (higher bits ignored) at
 * time now_ms. cb (may be NULL) is called at most once, before the function returns. */
void uwb_tdoa_engine_process(uwb_tdoa_engine_t *e, const uwb_tdoa3_t *pkt, uint64_t rx_ticks40,
                             uint32_t now_ms, uwb_tdoa_cb cb, void *ctx);

/* Count a received frame that is not TDoA3 (the tag's stRx counts every received frame, P2P
 * included, docs/lps_tdoa3.md §6.2). */
void uwb_tdoa_engine_count_rx(uwb_tdoa_engine_t *e);

#endif
