/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * A small noise-free TDoA3 world for the engine tests, built only from docs/lps_tdoa3.md §2-§4:
 * anchors and the tag each have a DW1000 clock (offset + drift); an anchor's packet carries its
 * 32-bit TX stamp and, for every anchor it has heard, that anchor's last seq, this anchor's 32-bit
 * RX stamp of it and the ToF in this anchor's ticks, all including the same antenna-delay
 * constant K; the tag stamps arrivals with its 40-bit clock plus K. Stamps are rounded to whole
 * ticks, so the engine's results differ from geometry by rounding only.
 */
#ifndef UWB_TEST_SIM_H
#define UWB_TEST_SIM_H

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "tdoa3_decode.h"
#include "physicalConstants.h"
#include "tdoa3_tag.h"

#define SIM_MAX_ANCHORS 8
#define SIM_K_TICKS 32951.36     /* LOCODECK_ANTENNA_DELAY */

typedef struct {
  double offset_ticks;
  double drift;                  /* fractional, 10e-6 = +10 ppm */
} sim_clock_t;

typedef struct {
  int n;
  double pos[SIM_MAX_ANCHORS][3];
  sim_clock_t clock[SIM_MAX_ANCHORS];
  uint8_t seq[SIM_MAX_ANCHORS];
  bool heard[SIM_MAX_ANCHORS][SIM_MAX_ANCHORS];      /* [receiver][sender] */
  uint8_t heard_seq[SIM_MAX_ANCHORS][SIM_MAX_ANCHORS];
  uint32_t heard_rx[SIM_MAX_ANCHORS][SIM_MAX_ANCHORS];
  bool send_tof;                 /* include ToF (hasDistance) in remote entries */
  bool send_position;            /* append the LPP position */
  double tag[3];
  sim_clock_t tag_clock;
} sim_t;

static double sim_ticks(const sim_clock_t *c, double t_s) {
  return c->offset_ticks + (1.0 + c->drift) * t_s * UWB_DW_TICK_HZ;
}

static double sim_dist(const double a[3], const double b[3]) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return sqrt(dx * dx + dy * dy + dz * dz);
}

static uint64_t sim_wrap(double ticks, double modulus) {
  return (uint64_t)fmod(floor(ticks + 0.5), modulus);
}

/* Eight anchors at the corners of a 4 x 3.5 x 3 m cage, drifts within +-10 ppm, the tag inside. */
static void sim_init_cage(sim_t *s, int n) {
  static const double corners[8][3] = {
    {0.0, 0.0, 0.0}, {4.0, 0.0, 0.0}, {4.0, 3.5, 0.0}, {0.0, 3.5, 0.0},
    {0.0, 0.0, 3.0}, {4.0, 0.0, 3.0}, {4.0, 3.5, 3.0}, {0.0, 3.5, 3.0},
  };
  static const double drift_ppm[8] = {9.5, -7.25, 3.0, -10.0, 0.5, 6.75, -2.5, 8.0};
  memset(s, 0, sizeof *s);
  s->n = n;
  for (int i = 0; i < n; i++) {
    memcpy(s->pos[i], corners[i], sizeof corners[i]);
    s->clock[i].offset_ticks = 1.0e11 * (double)(i + 1) + 12345.0 * (double)i;
    s->clock[i].drift = drift_ppm[i] * 1e-6;
  }
  s->send_tof = true;
  s->send_position = true;
  s->tag[0] = 1.3;
  s->tag[1] = 2.1;
  s->tag[2] = 0.9;
  s->tag_clock.offset_ticks = 5.0e11;
  s->tag_clock.drift = 4.0e-6;
}

/* Anchor i transmits at true time t_s. Fills the packet and the tag's 40-bit RX stamp and
 * arrival time, and lets every other anchor hear it. */
static void sim_tx(sim_t *s, int i, double t_s, uwb_tdoa3_t *pkt, uint64_t *rx40, double *t_rx_s) {
  memset(pkt, 0, sizeof *pkt);
  s->seq[i] = (uint8_t)((s->seq[i] + 1u) & 0x7Fu);
  pkt->anchor_id = (uint8_t)i;
  pkt->seq = s->seq[i];
  pkt->tx_time = (uint32_t)sim_wrap(sim_ticks(&s->clock[i], t_s), 4294967296.0);
  for (int j = 0; j < s->n; j++) {
    if (j == i || !s->heard[i][j]) {
      continue;
    }
    uwb_remote_t *r = &pkt->remotes[pkt->remote_count++];
    r->id = (uint8_t)j;
    r->seq = s->heard_seq[i][j];
    r->rx_time = s->heard_rx[i][j];
    if (s->send_tof) {
      const double tof = sim_dist(s->pos[i], s->pos[j]) / SPEED_OF_LIGHT * UWB_DW_TICK_HZ *
                         (1.0 + s->clock[i].drift);
      r->has_tof = true;
      r->tof = (uint16_t)floor(tof + SIM_K_TICKS + 0.5);
    }
  }
  if (s->send_position) {
    pkt->has_position = true;
    for (int k = 0; k < 3; k++) {
      pkt->position[k] = (float)s->pos[i][k];
    }
  }
  for (int j = 0; j < s->n; j++) {
    if (j == i) {
      continue;
    }
    const double arrival = t_s + sim_dist(s->pos[i], s->pos[j]) / SPEED_OF_LIGHT;
    s->heard[j][i] = true;
    s->heard_seq[j][i] = s->seq[i];
    s->heard_rx[j][i] =
        (uint32_t)sim_wrap(sim_ticks(&s->clock[j], arrival) + SIM_K_TICKS, 4294967296.0);
  }
  *t_rx_s = t_s + sim_dist(s->pos[i], s->tag) / SPEED_OF_LIGHT;
  *rx40 = sim_wrap(sim_ticks(&s->tag_clock, *t_rx_s) + SIM_K_TICKS, 1099511627776.0);
}

/* A deterministic generator for schedule jitter (explicit seed, no global state). */
static uint32_t sim_lcg(uint32_t *state) {
  *state = *state * 1664525u + 1013904223u;
  return *state >> 8;
}

#endif
