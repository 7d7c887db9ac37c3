/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: arbitrary datagrams into the SITL's CRTP dispatcher (every port, the
 * link frames on the app channel, log and param subsystems, the drone behind them); the link
 * frames alone are fuzzed by firmware/link/fuzz/fuzz_link.c.
 * Input: records [n][n bytes of one datagram: CRTP header + payload], n <= 31; the seeds are
 * firmware/link/fuzz/make_seeds.py's.
 * ADVANCE targets within the 600 s the DUT accepts are capped at 10 s past the current time, so
 * a run stays short (such a target is legitimate, it just simulates that long); farther ones go
 * through and must be refused. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "sitl.h"

#define MAX_ADVANCE_US 10000000u

static size_t sent;

static void sink(void *ctx, const crtp_packet_t *pk)
{
  (void)ctx;
  sent += pk->size;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  static sitl_t s;
  crtp_sink_t out = {sink, NULL};
  if (sitl_init(&s, 0x26, 1, out) != 0) {
    __builtin_trap();
  }
  size_t i = 0;
  while (i < size) {
    size_t n = data[i++];
    if (n > 1 + CRTP_MAX_DATA || n > size - i) {
      break;
    }
    if (n == 0 || crtp_header_is_null(data[i])) {
      i += n;
      continue;
    }
    crtp_packet_t pk;
    pk.port = (uint8_t)(data[i] >> 4);
    pk.channel = (uint8_t)(data[i] & 0x03u);
    pk.size = (uint8_t)(n - 1u);
    memcpy(pk.data, &data[i + 1], pk.size);
    i += n;
    if (pk.port == CRTP_PORT_PLATFORM && pk.channel == 2 && pk.size == 10 && pk.data[0] == LINK_T_ADVANCE) {
      uint64_t t = 0;
      memcpy(&t, &pk.data[2], 8);
      if (t > s.now_us + MAX_ADVANCE_US && t - s.now_us <= LINK_MAX_ADVANCE_US) {
        t = s.now_us + MAX_ADVANCE_US;
        memcpy(&pk.data[2], &t, 8);
      }
    }
    sitl_handle(&s, &pk);
  }
  return 0;
}
