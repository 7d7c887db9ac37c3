/* SPDX-License-Identifier: GPL-3.0-or-later */
/* lpsTdoa3Tag.c's receive path on Bitcraze's TDoA engine; the steps are in tdoa3_tag.h. */
#include "tdoa3_tag.h"

#include <stddef.h>

#include "tdoaStats.h"
#include "tdoaStorage.h"

#define SEQ_MASK 0x7Fu

static struct {
  uwb_tag_cb cb;
  void *ctx;
  float std_dev;
} pending;

static void send_to_estimator(tdoaMeasurement_t *m)
{
  m->stdDev = pending.std_dev;
  if (pending.cb != NULL) {
    pending.cb(pending.ctx, m);
  }
}

void uwb_tag_init(uwb_tag_t *t, uint32_t now_ms, tdoaEngineMatchingAlgorithm_t algo)
{
  tdoaEngineInit(&t->engine, now_ms, send_to_estimator, UWB_DW_TICK_HZ, algo);
  t->std_dev = TDOA_ENGINE_MEASUREMENT_NOISE_STD;
}

void uwb_tag_count_rx(uwb_tag_t *t)
{
  STATS_CNT_RATE_EVENT(&t->engine.stats.packetsReceived);
}

void uwb_tag_on_event(uwb_tag_t *t, uint32_t now_ms)
{
  tdoaStatsUpdate(&t->engine.stats, now_ms);
}

/* lpsTdoa3Tag.c updateRemoteData. */
static void update_remote_data(uwb_tag_t *t, tdoaAnchorContext_t *an, const uwb_tdoa3_t *pkt)
{
  tdoaStats_t *stats = &t->engine.stats;
  for (uint8_t i = 0; i < pkt->remote_count && i < UWB_TDOA3_MAX_REMOTES; i++) {
    const uwb_remote_t *r = &pkt->remotes[i];
    if (r->rx_time != 0u) {
      tdoaStorageSetRemoteRxTime(an, r->id, (int64_t)r->rx_time, (uint8_t)(r->seq & SEQ_MASK));
    }
    if (r->has_tof && r->tof != 0u) {
      tdoaStorageSetRemoteTimeOfFlight(an, r->id, (int64_t)r->tof);
      if (tdoaStorageGetId(an) == stats->anchorId && r->id == stats->remoteAnchorId) {
        stats->tof = r->tof;
      }
    }
  }
}

void uwb_tag_process(uwb_tag_t *t, const uwb_tdoa3_t *pkt, uint64_t rx_ticks40, uint32_t now_ms,
                     uwb_tag_cb cb, void *ctx)
{
  uwb_tag_count_rx(t);
  tdoaAnchorContext_t an;
  tdoaEngineGetAnchorCtxForPacketProcessing(&t->engine, pkt->anchor_id, now_ms, &an);
  update_remote_data(t, &an, pkt);

  const int64_t rx = (int64_t)(rx_ticks40 & UWB_TS_MASK40);
  const int64_t tx = (int64_t)pkt->tx_time;
  pending.cb = cb;
  pending.ctx = ctx;
  pending.std_dev = t->std_dev;
  (void)tdoaEngineProcessPacketFiltered(&t->engine, &an, tx, rx, false, 0);
  pending.cb = NULL;
  pending.ctx = NULL;

  tdoaStorageSetRxTxData(&an, rx, tx, (uint8_t)(pkt->seq & SEQ_MASK));
  if (pkt->has_position) {
    tdoaStorageSetAnchorPosition(&an, pkt->position[0], pkt->position[1], pkt->position[2]);
  }
}
