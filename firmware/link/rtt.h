/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The link frames over SEGGER RTT (firmware/LINK_FRAMES.md §10): a control block laid out as
 * SEGGER's (SEGGER_RTT.h: the "SEGGER RTT" id, then one up and one down buffer descriptor), so
 * that OpenOCD's `rtt setup` finds it and its RTT server moves the bytes over SWD; the link's
 * numbered packets travel on it length-prefixed (one length byte, 1..LINK_MTU, then the packet).
 * Portable C: no OS, no allocation, no globals; the app owns the control block and the buffers.
 *
 * The debugger reads and writes target memory while the target runs, so the offsets are
 * volatile and every data copy is fenced before the offset that publishes it (SEGGER's order:
 * the data, then WrOff or RdOff). The target writes the up buffer's WrOff and the down buffer's
 * RdOff; the debugger the other two. A ring holds at most size - 1 bytes (RdOff == WrOff: empty).
 */
#ifndef LINK_RTT_H
#define LINK_RTT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define RTT_ID "SEGGER RTT"
#define RTT_ID_LEN 16u
#define RTT_MODE_NO_BLOCK_SKIP 0u  /* SEGGER_RTT_MODE_NO_BLOCK_SKIP: a write that does not fit is dropped */

/* SEGGER_RTT_BUFFER_UP / _DOWN: 24 bytes on a 32-bit target, as OpenOCD reads them. */
typedef struct {
  const char *name;
  uint8_t *buf;
  unsigned size;
  volatile unsigned wr;
  volatile unsigned rd;
  unsigned flags;
} rtt_ring_t;

/* SEGGER_RTT_CB with one buffer each way. The app defines the one object, named _SEGGER_RTT as
 * SEGGER's is, so the bench finds its address in the ELF's symbols (make rtt-server). */
typedef struct {
  volatile char id[RTT_ID_LEN];
  int32_t max_up;
  int32_t max_down;
  rtt_ring_t up;
  rtt_ring_t down;
} rtt_cb_t;

/* The link over one control block, and what it could not carry. */
typedef struct {
  rtt_cb_t *cb;
  uint32_t up_dropped;   /* packets not sent: the up buffer was full (never blocks) */
  uint32_t bad_len;      /* down length bytes of 0 or > LINK_MTU, skipped one byte each */
} rtt_link_t;

/* Fills cb (buffers of up_size and down_size bytes, each at least LINK_MTU + 2) and writes the id
 * last, so a debugger never finds a half-made block. */
void rtt_link_init(rtt_link_t *lk, rtt_cb_t *cb, uint8_t *up, unsigned up_size, uint8_t *down,
                   unsigned down_size);
/* Sends one packet (1..LINK_MTU bytes) as its length byte and the packet, all or nothing: false
 * (and up_dropped + 1) when the up buffer lacks room. */
bool rtt_link_send(rtt_link_t *lk, const uint8_t *pkt, size_t len);
/* The next complete packet of the down buffer into out (LINK_MTU bytes), its length; 0 when
 * none is complete yet (a partial one stays in the buffer). */
size_t rtt_link_take(rtt_link_t *lk, uint8_t *out);

#endif
