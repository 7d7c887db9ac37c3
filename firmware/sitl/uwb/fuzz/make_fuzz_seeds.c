/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Writes the seed corpus of fuzz_tdoa3 into the directory argv[1]: short reception streams of the
 * simulated anchor world (tests/sim.h), encoded as anchor TDoA3 frames (docs/lps_tdoa3.md §1, §2.1)
 * in fuzz_tdoa3's record layout [len u8][dt_ms u8][rx_step u32 LE][frame]. Seeds give the fuzzer
 * valid streams that reach clock correction, matching and the estimator from the first run.
 */
#include <stdio.h>
#include <string.h>

#include "sim.h"

#define MAX_SEED 8192u

static size_t put_u32(uint8_t *p, uint32_t v) {
  for (unsigned i = 0; i < 4u; i++) {
    p[i] = (uint8_t)(v >> (8u * i));
  }
  return 4u;
}

static size_t put_f32(uint8_t *p, float f) {
  uint32_t bits;
  memcpy(&bits, &f, sizeof bits);
  return put_u32(p, bits);
}

/* Anchor MAC header (FCF 0xDC41, seq 0, PAN 0, broadcast dest, src 0xBCCF00000000000n) + payload. */
static size_t encode_frame(const uwb_tdoa3_t *pkt, uint8_t *f) {
  static const uint8_t header[21] = {0x41, 0xDC, 0x00, 0x00, 0x00, 0xFF, 0x00, 0x00, 0x00, 0x00, 0x00,
                                     0xCF, 0xBC, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xCF, 0xBC};
  memcpy(f, header, sizeof header);
  f[13] = pkt->anchor_id;
  size_t at = sizeof header;
  f[at++] = UWB_PACKET_TYPE_TDOA3;
  f[at++] = pkt->seq;
  at += put_u32(&f[at], pkt->tx_time);
  f[at++] = pkt->remote_count;
  for (unsigned i = 0; i < pkt->remote_count; i++) {
    const uwb_remote_t *r = &pkt->remotes[i];
    f[at++] = r->id;
    f[at++] = (uint8_t)(r->seq | (r->has_tof ? 0x80u : 0u));
    at += put_u32(&f[at], r->rx_time);
    if (r->has_tof) {
      f[at++] = (uint8_t)(r->tof & 0xFFu);
      f[at++] = (uint8_t)(r->tof >> 8);
    }
  }
  if (pkt->has_position) {
    f[at++] = 0xF0;
    f[at++] = 0x01;
    for (unsigned i = 0; i < 3u; i++) {
      at += put_f32(&f[at], pkt->position[i]);
    }
  }
  return at;
}

static int write_seed(const char *dir, const char *name, int anchors, int packets, bool tof) {
  sim_t w;
  sim_init_cage(&w, anchors);
  w.send_tof = tof;
  w.tag_clock.offset_ticks = 1099511627776.0 - 0.05 * UWB_DW_TICK_HZ; /* 40-bit wrap inside */
  static uint8_t seed[MAX_SEED];
  size_t at = 0;
  uint32_t last_ms = 0;
  uint64_t last_rx = 0;
  uint32_t lcg = (uint32_t)anchors;
  for (int k = 0; k < packets; k++) {
    uwb_tdoa3_t pkt;
    uint64_t rx40;
    double t_rx;
    const double jitter = (double)(sim_lcg(&lcg) % 1000u) * 1e-6; /* 0..1 ms */
    sim_tx(&w, k % anchors, 0.004 * k + jitter, &pkt, &rx40, &t_rx);
    uint8_t frame[UWB_FRAME_MAX_LEN];
    const size_t len = encode_frame(&pkt, frame);
    const uint32_t now_ms = (uint32_t)(t_rx * 1000.0);
    if (at + 6u + len > sizeof seed) {
      break;
    }
    seed[at++] = (uint8_t)len;
    seed[at++] = (uint8_t)(now_ms - last_ms);
    at += put_u32(&seed[at], (uint32_t)((rx40 - last_rx) & UWB_TS_MASK40));
    memcpy(&seed[at], frame, len);
    at += len;
    last_ms = now_ms;
    last_rx = rx40;
  }
  char path[512];
  if (snprintf(path, sizeof path, "%s/%s", dir, name) >= (int)sizeof path) {
    fprintf(stderr, "make_fuzz_seeds: directory name too long\n");
    return 1;
  }
  FILE *f = fopen(path, "wb");
  if (f == NULL || fwrite(seed, 1, at, f) != at || fclose(f) != 0) {
    fprintf(stderr, "make_fuzz_seeds: cannot write %s\n", path);
    return 1;
  }
  return 0;
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: make_fuzz_seeds <dir>\n");
    return 2;
  }
  return write_seed(argv[1], "two_anchors", 2, 24, true) | write_seed(argv[1], "cage8", 8, 40, true) |
         write_seed(argv[1], "no_tof", 4, 24, false);
}
