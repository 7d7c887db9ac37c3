/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The link frames over SEGGER RTT: see rtt.h and firmware/LINK_FRAMES.md §10. */
#include "rtt.h"

#include <stdatomic.h>
#include <string.h>

#include "linkframe.h"

static unsigned ring_used(const rtt_ring_t *r, unsigned wr, unsigned rd)
{
  return wr >= rd ? wr - rd : r->size - (rd - wr);
}

/* Copies n bytes out of r from offset rd (n <= used), wrapping. */
static void ring_copy_out(const rtt_ring_t *r, unsigned rd, uint8_t *out, unsigned n)
{
  unsigned first = r->size - rd < n ? r->size - rd : n;
  memcpy(out, r->buf + rd, first);
  memcpy(out + first, r->buf, n - first);
}

void rtt_link_init(rtt_link_t *lk, rtt_cb_t *cb, uint8_t *up, unsigned up_size, uint8_t *down,
                   unsigned down_size)
{
  static const char id[RTT_ID_LEN] = RTT_ID;
  lk->cb = cb;
  lk->up_dropped = 0;
  lk->bad_len = 0;
  cb->max_up = 1;
  cb->max_down = 1;
  cb->up = (rtt_ring_t){"HilUp", up, up_size, 0u, 0u, RTT_MODE_NO_BLOCK_SKIP};
  cb->down = (rtt_ring_t){"HilDown", down, down_size, 0u, 0u, RTT_MODE_NO_BLOCK_SKIP};
  atomic_thread_fence(memory_order_release);
  for (unsigned i = 0; i < RTT_ID_LEN; i++) {
    cb->id[i] = id[i];
  }
}

bool rtt_link_send(rtt_link_t *lk, const uint8_t *pkt, size_t len)
{
  rtt_ring_t *r = &lk->cb->up;
  unsigned wr = r->wr;
  unsigned rd = r->rd;
  if (len == 0u || len > LINK_MTU || len + 1u > r->size - 1u - ring_used(r, wr, rd)) {
    lk->up_dropped++;
    return false;
  }
  uint8_t framed[LINK_MTU + 1u];
  framed[0] = (uint8_t)len;
  memcpy(framed + 1, pkt, len);
  unsigned n = (unsigned)len + 1u;
  unsigned first = r->size - wr < n ? r->size - wr : n;
  memcpy(r->buf + wr, framed, first);
  memcpy(r->buf, framed + first, n - first);
  atomic_thread_fence(memory_order_release);
  r->wr = (wr + n) % r->size;
  return true;
}

size_t rtt_link_take(rtt_link_t *lk, uint8_t *out)
{
  rtt_ring_t *r = &lk->cb->down;
  for (;;) {
    unsigned wr = r->wr;
    unsigned rd = r->rd;
    atomic_thread_fence(memory_order_acquire);
    unsigned used = ring_used(r, wr, rd);
    if (used == 0u) {
      return 0;
    }
    uint8_t len = r->buf[rd];
    if (len == 0u || len > LINK_MTU) {
      lk->bad_len++;
      atomic_thread_fence(memory_order_release);
      r->rd = (rd + 1u) % r->size;
      continue;
    }
    if (used < len + 1u) {
      return 0;
    }
    ring_copy_out(r, (rd + 1u) % r->size, out, len);
    atomic_thread_fence(memory_order_release);
    r->rd = (rd + 1u + len) % r->size;
    return len;
  }
}
