/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: the link frames alone (linkframe.c), no CRTP stack behind them.
 * Input: records [n][n bytes of one CRTP datagram: header + payload], n <= 31, the format of
 * cf-sitl's fuzz_crtp too, so both start from the seeds of make_seeds.py. The app-channel
 * records (port 13, channel 2: LINK_FRAMES.md) go to the reassembler; the others are skipped.
 * Checked: at most two errors per packet, every message within the sizes of §3 and §4, every
 * error reported by link_tx_error, and every UWB frame through the DUT's encoder
 * (link_tx_uwb) and back through link_frame_rebuild byte for byte, a version-3 UWB_RX_DELTA's
 * rebuilt frame (against the receiver's references, §3.2) included; a delta refused for want of a
 * reference (NO_REF) never yields a message. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "linkframe.h"

#define CRTP_PORT_APP 13u
#define CRTP_CHANNEL_APP 2u
#define CRTP_MAX_DATA 30u /* = LINK_MTU */
#define UWB_TX_HEADER 13u /* type, seq, body_len, tx_ticks u40, t_us u40 */

/* The packets of one link_tx_uwb call, concatenated back into the message body. */
typedef struct {
  uint8_t type, body_len;
  size_t got, packets;
  uint8_t body[LINK_FRAME_MAX];
} uwb_capture_t;

static void check(int ok)
{
  if (!ok) {
    __builtin_trap();
  }
}

static void capture_uwb(void *ctx, const uint8_t *pkt, size_t len)
{
  uwb_capture_t *c = ctx;
  check(len >= 2 && len <= LINK_MTU);
  size_t header = 2;
  if (c->packets++ == 0) {
    check(len > UWB_TX_HEADER && pkt[0] >= LINK_T_UWB_TX && pkt[0] <= LINK_T_UWB_TX + LINK_FORM_TDOA3);
    c->type = pkt[0];
    c->body_len = pkt[2];
    header = UWB_TX_HEADER;
  } else {
    check(pkt[0] == LINK_T_CONT);
  }
  check(c->got + (len - header) <= sizeof(c->body));
  memcpy(c->body + c->got, pkt + header, len - header);
  c->got += len - header;
}

static void count_packet(void *ctx, const uint8_t *pkt, size_t len)
{
  (void)pkt;
  check(len >= 2 && len <= LINK_MTU);
  (*(size_t *)ctx)++;
}

static void check_uwb_round_trip(const link_msg_t *m)
{
  uwb_capture_t c;
  memset(&c, 0, sizeof(c));
  link_tx_t tx;
  link_tx_init(&tx, capture_uwb, &c);
  link_tx_uwb(&tx, m->data, m->len, m->rx_ticks, m->dt_us);
  check(c.packets >= 1 && c.got == c.body_len);
  uint8_t back[LINK_FRAME_MAX];
  size_t n = link_frame_rebuild((uint8_t)(c.type - LINK_T_UWB_TX), c.body, c.got, back);
  check(n == m->len && memcmp(back, m->data, n) == 0);
}

static void check_message(const link_rx_t *rx, const link_msg_t *m)
{
  if (m->kind == LINK_MSG_UWB) {
    check(m->data == rx->frame && m->len > LINK_MAC_HEADER_LEN && m->len <= LINK_FRAME_MAX);
    check(m->rx_ticks < (1ull << 40) && m->dt_us < (1u << 24));
    check_uwb_round_trip(m);
  } else if (m->kind == LINK_MSG_TABLE) {
    check(m->data == rx->body && m->len >= 1 && m->len <= LINK_TABLE_MAX);
  } else if (m->kind == LINK_MSG_PLANT_STATE) {
    check(m->dt_us < (1u << 24));
    for (unsigned k = 0; k < 3; k++) {
      check(m->pos[k] >= -8388.609f && m->pos[k] <= 8388.608f && m->vel[k] >= -32.769f && m->vel[k] <= 32.768f);
      check(m->acc[k] >= -65.537f && m->acc[k] <= 65.535f && m->omega[k] >= -32.769f && m->omega[k] <= 32.768f);
    }
    for (unsigned k = 0; k < 4; k++) {
      check(m->q[k] >= -1.0001f && m->q[k] <= 1.0001f);
    }
  } else {
    check(m->kind == LINK_MSG_HELLO || m->kind == LINK_MSG_ADVANCE || m->kind == LINK_MSG_IDEAL_POS);
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  static link_rx_t rx;
  size_t upstream = 0;
  link_tx_t tx;
  link_rx_init(&rx);
  link_tx_init(&tx, count_packet, &upstream);
  size_t i = 0;
  while (i < size) {
    size_t n = data[i++];
    if (n > 1 + CRTP_MAX_DATA || n > size - i) {
      break;
    }
    if (n == 0 || (data[i] >> 4) != CRTP_PORT_APP || (data[i] & 0x03u) != CRTP_CHANNEL_APP) {
      i += n;
      continue;
    }
    link_rx_result_t res;
    link_rx_feed(&rx, &data[i + 1], n - 1, &res);
    i += n;
    check(res.nerr <= 2);
    for (uint8_t k = 0; k < res.nerr; k++) {
      check(res.err[k].code != LINK_E_NO_REF || (!res.has_msg && res.err[k].rx_type == LINK_T_UWB_RX_DELTA));
    }
    for (uint8_t k = 0; k < res.nerr; k++) {
      link_tx_error(&tx, &res.err[k]);
    }
    if (res.has_msg) {
      check_message(&rx, &res.msg);
    }
  }
  check(upstream == tx.errors);
  return 0;
}
