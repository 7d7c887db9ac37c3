/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Bitcraze's TDoA engine and clock correction behind the tag's receive path (tdoa3_tag.h),
 * against docs/lps_tdoa3.md §4. */
#include <string.h>

#include "check.h"
#include "clockCorrectionEngine.h"
#include "sim.h"
#include "tdoa3_tag.h"

#define TICK_M (SPEED_OF_LIGHT / UWB_DW_TICK_HZ) /* 4.69 mm */
#define ST(f, counter) ((f)->e.engine.stats.counter.rateCounter.count)
#define SLOT(f, i) ((f)->e.engine.anchorInfoArray[i])
#define MASK32 TDOA_ENGINE_TRUNCATE_TO_ANCHOR_TS_BITMAP
#define MAX_MEAS 4096

typedef struct {
  int count;
  tdoaMeasurement_t m[MAX_MEAS];
  double t_s[MAX_MEAS];
  double now_t_s;        /* arrival time of the packet being processed */
} sink_t;

static void sink_cb(void *ctx, const tdoaMeasurement_t *m) {
  sink_t *s = ctx;
  if (s->count < MAX_MEAS) {
    s->t_s[s->count] = s->now_t_s;
    s->m[s->count++] = *m;
  }
}

/* The world, the engine under test and its sink; one test uses them at a time. */
typedef struct {
  sim_t w;
  uwb_tag_t e;
  sink_t sink;
} fixture_t;

static fixture_t fixture;

static fixture_t *setup(int anchors, tdoaEngineMatchingAlgorithm_t algo) {
  memset(&fixture.sink, 0, sizeof fixture.sink);
  sim_init_cage(&fixture.w, anchors);
  uwb_tag_init(&fixture.e, 0, algo);
  return &fixture;
}

/* Anchor i transmits at t_s and the tag processes it (unless tag_deaf) at now = 1000 ms + t. */
static void step(fixture_t *f, int i, double t_s, bool tag_deaf) {
  uwb_tdoa3_t pkt;
  uint64_t rx40;
  double t_rx;
  sim_tx(&f->w, i, t_s, &pkt, &rx40, &t_rx);
  if (!tag_deaf) {
    f->sink.now_t_s = t_rx;
    uwb_tag_process(&f->e, &pkt, rx40, (uint32_t)(1000.0 + t_rx * 1000.0), sink_cb, &f->sink);
  }
}

/* The geometric truth of a measurement: d(T, An) - d(T, Ar). */
static double sim_expected(const sim_t *s, int ar, int an) {
  return sim_dist(s->tag, s->pos[an]) - sim_dist(s->tag, s->pos[ar]);
}

/* --- clock correction --------------------------------------------------------------------- */

static void test_cc_candidate(void) {
  CHECK_NEAR(clockCorrectionEngineCalculate(2000, 1000, 1500, 1000, MASK32), 2.0, 0.0);
  CHECK_NEAR(clockCorrectionEngineCalculate(2000, 1000, 1000, 1000, MASK32), -1.0, 0.0);
  /* 32-bit wrap of both clocks: new < old in raw value. */
  CHECK_NEAR(clockCorrectionEngineCalculate(0x100000010ull, 0xFFFFFFF0ull, 0x10ull, 0xFFFFFFF0ull, MASK32), 1.0, 0.0);
  /* The 40-bit tag clock is used modulo 2^32 as well. */
  CHECK_NEAR(clockCorrectionEngineCalculate(0x0000000100ull, 0xFFFFFFFF00ull, 0x300ull, 0x100ull, MASK32), 1.0, 0.0);
}

static void test_cc_gate_bucket_fallback(void) {
  clockCorrectionStorage_t c = {0.0, 0};
  const double base = 1.0 + 5e-6;
  /* Empty bucket, in spec: taken as the new reference, not reliable. */
  CHECK(!clockCorrectionEngineUpdate(&c, base));
  CHECK_NEAR(c.clockCorrection, base, 0.0);
  CHECK_EQ(c.clockCorrectionBucket, 0);
  /* Within 0.03 ppm: reliable, filtered 0.1 old + 0.9 new, bucket + 1. */
  const double near = base + 2e-8;
  CHECK(clockCorrectionEngineUpdate(&c, near));
  CHECK_NEAR(c.clockCorrection, base * 0.1 + near * 0.9, 1e-15);
  CHECK_EQ(c.clockCorrectionBucket, 1);
  /* Bucket saturates at 4. */
  for (int i = 0; i < 6; i++) {
    CHECK(clockCorrectionEngineUpdate(&c, c.clockCorrection));
  }
  CHECK_EQ(c.clockCorrectionBucket, 4);
  /* Outside the gate: each rejection drains one, cc untouched. */
  const double kept = c.clockCorrection;
  for (int i = 0; i < 4; i++) {
    CHECK(!clockCorrectionEngineUpdate(&c, kept + 1e-7));
    CHECK_NEAR(c.clockCorrection, kept, 0.0);
  }
  CHECK_EQ(c.clockCorrectionBucket, 0);
  /* Bucket empty: an out-of-spec candidate (+30 ppm) is ignored, an in-spec one is adopted. */
  CHECK(!clockCorrectionEngineUpdate(&c, 1.0 + 3e-5));
  CHECK_NEAR(c.clockCorrection, kept, 0.0);
  CHECK(!clockCorrectionEngineUpdate(&c, 1.0 - 1.5e-5));
  CHECK_NEAR(c.clockCorrection, 1.0 - 1.5e-5, 0.0);
  /* The gate is exclusive: exactly 0.03 ppm away is rejected. */
  clockCorrectionStorage_t d = {1.0, 1};
  CHECK(!clockCorrectionEngineUpdate(&d, 1.0 + 0.03e-6 + 1e-15));
  /* A -1 candidate (zero tx interval) never passes. */
  CHECK(!clockCorrectionEngineUpdate(&d, -1.0));
}

/* --- the engine on the simulated world ------------------------------------------------------ */

static void test_three_packets_before_reliable(void) {
  fixture_t *f = setup(2, TdoaEngineMatchingAlgorithmRandom);
  step(f, 0, 0.000, false);
  CHECK_EQ(ST(f, timeIsGood), 0);
  step(f, 0, 0.020, false);
  CHECK_EQ(ST(f, timeIsGood), 0);  /* first candidate: adopted as reference only */
  step(f, 0, 0.040, false);
  CHECK_EQ(ST(f, timeIsGood), 1);
  CHECK_EQ(ST(f, packetsReceived), 3);
  CHECK_EQ(ST(f, contextMissCount), 1);
  CHECK_EQ(ST(f, contextHitCount), 2);
  CHECK_EQ(ST(f, clockCorrectionCount), 1);    /* anchor 0 is the default log_id */
  CHECK_NEAR(f->e.engine.stats.clockCorrection, (1.0 + f->w.tag_clock.drift) / (1.0 + f->w.clock[0].drift), 1e-7);
}

/* 8 anchors at ~50 Hz each with jitter for 1.5 s; the tag's 40-bit clock wraps after 0.5 s and
 * every anchor's 32-bit stamps wrap every 67 ms. Every measurement matches geometry. */
static void test_geometry(tdoaEngineMatchingAlgorithm_t algo) {
  fixture_t *f = setup(8, algo);
  f->w.tag_clock.offset_ticks = 1099511627776.0 - 0.5 * UWB_DW_TICK_HZ;
  uint32_t lcg = 1u;
  for (int k = 0; k < 600; k++) {
    const double jitter = (double)(sim_lcg(&lcg) % 1000u) * 1e-6; /* 0..1 ms */
    step(f, k % 8, 0.0025 * k + jitter, false);
  }
  const sink_t *sink = &f->sink;
  CHECK_EQ(ST(f, packetsReceived), 600);
  CHECK_EQ(ST(f, timeIsGood), 600 - 2 * 8);  /* all but the first two packets of each anchor */
  CHECK_EQ(ST(f, suitableDataFound), ST(f, timeIsGood));
  CHECK_EQ(ST(f, packetsToEstimator), ST(f, suitableDataFound));
  CHECK_EQ(sink->count, (int)ST(f, packetsToEstimator));
  bool pair_seen[8][8] = {{false}};
  double max_err = 0.0;
  double sum_sq = 0.0;
  for (int i = 0; i < sink->count; i++) {
    const tdoaMeasurement_t *m = &sink->m[i];
    const int ar = m->anchorIds[0], an = m->anchorIds[1];
    CHECK(ar != an && ar < 8 && an < 8);
    pair_seen[ar][an] = true;
    const double err = fabs((double)m->distanceDiff - sim_expected(&f->w, ar, an));
    max_err = err > max_err ? err : max_err;
    sum_sq += err * err;
    CHECK(m->anchorPositions[1].x == (float)f->w.pos[an][0] && m->anchorPositions[0].y == (float)f->w.pos[ar][1]);
    CHECK(m->stdDev == 0.15f);
  }
  /* Rounding bound: five stamps (two tag RX, the anchor's TX and RX, the ToF) of half a tick
   * each, < 1 tick of int64 truncation, and the clock-correction ratio (two stamps over >= 20 ms)
   * applied to delta <= 20 ms: < 1 tick. Total < 4.5 ticks. */
  CHECK(max_err < 4.5 * TICK_M);
  CHECK(sqrt(sum_sq / sink->count) < 1.5 * TICK_M);
  printf("  match %d: %d measurements, max |error| %.2f mm, rms %.2f mm\n", (int)algo, sink->count,
         max_err * 1000.0, sqrt(sum_sq / sink->count) * 1000.0);
  /* The log values for the default pair (logId 0, logOthrId 1). */
  const double tof01 = sim_dist(f->w.pos[0], f->w.pos[1]) / SPEED_OF_LIGHT * UWB_DW_TICK_HZ *
                       (1.0 + f->w.clock[0].drift) + SIM_K_TICKS;
  CHECK_NEAR(f->e.engine.stats.tof, tof01, 0.5);
  CHECK_NEAR(f->e.engine.stats.tdoa, sim_expected(&f->w, 0, 1), 4.5 * TICK_M);
  if (algo == TdoaEngineMatchingAlgorithmRandom) {
    int pairs = 0;
    for (int a = 0; a < 8; a++) {
      for (int b = 0; b < 8; b++) {
        pairs += pair_seen[a][b] ? 1 : 0;
      }
    }
    CHECK_EQ(pairs, 56);  /* every ordered pair */
  } else {
    /* Round-robin order: the youngest other anchor is always the previous sender. */
    for (int i = 0; i < sink->count; i++) {
      CHECK_EQ(sink->m[i].anchorIds[0], (sink->m[i].anchorIds[1] + 7) % 8);
    }
  }
}

/* 3 anchors round-robin: random walks through the candidates; the offset is 8-bit. */
static void test_random_offset(void) {
  fixture_t *f = setup(3, TdoaEngineMatchingAlgorithmRandom);
  for (int k = 0; k < 900; k++) {
    step(f, k % 3, 0.005 * k, false);
  }
  CHECK_EQ(f->e.engine.matching.offset, (uint8_t)ST(f, timeIsGood));
  int ar_of_an2[3] = {0, 0, 0};
  for (int i = 0; i < f->sink.count; i++) {
    if (f->sink.m[i].anchorIds[1] == 2) {
      ar_of_an2[f->sink.m[i].anchorIds[0]]++;
    }
  }
  CHECK(ar_of_an2[0] > 50 && ar_of_an2[1] > 50 && ar_of_an2[2] == 0);
}

/* The seq An reports for Ar must equal the seq of the last Ar packet the tag stored. */
static void test_seq_matching(void) {
  fixture_t *f = setup(2, TdoaEngineMatchingAlgorithmRandom);
  double t = 0.0;
  for (int k = 0; k < 10; k++, t += 0.01) {
    step(f, k % 2, t, false);
  }
  const int before = f->sink.count;
  CHECK(before > 0);
  /* The tag misses A0's packet that A1 hears: A1's next packet reports a seq the tag never saw. */
  step(f, 0, t, true);
  t += 0.01;
  const uint32_t time_before = ST(f, timeIsGood);
  step(f, 1, t, false);
  t += 0.01;
  CHECK_EQ(ST(f, timeIsGood), time_before + 1);  /* the clock correction is fine ... */
  CHECK_EQ(f->sink.count, before);               /* ... but there is no match */
  /* A0's next packet matches A1's latest again. */
  step(f, 0, t, false);
  CHECK_EQ(f->sink.count, before + 1);
  CHECK_EQ(f->sink.m[before].anchorIds[0], 1);
  CHECK_EQ(f->sink.m[before].anchorIds[1], 0);
}

/* Remote RX entries are valid for 30 ms. */
static void test_remote_rx_expiry(void) {
  for (int variant = 0; variant < 2; variant++) {
    fixture_t *f = setup(2, TdoaEngineMatchingAlgorithmRandom);
    double t = 0.0;
    for (int k = 0; k < 10; k++, t += 0.005) {
      step(f, k % 2, t, false);
    }
    /* k = 9 was A1 at t - 5 ms, reporting A0's packet of t - 10 ms. A1 now sends once more with
     * no remote entries after 20 ms (its stored entry for A0 is still valid) or 40 ms (expired). */
    const int before = f->sink.count;
    const double gap = variant == 0 ? 0.020 : 0.040;
    uwb_tdoa3_t pkt;
    uint64_t rx40;
    double t_rx;
    sim_tx(&f->w, 1, t - 0.005 + gap, &pkt, &rx40, &t_rx);
    pkt.remote_count = 0;
    const uint32_t time_before = ST(f, timeIsGood);
    f->sink.now_t_s = t_rx;
    uwb_tag_process(&f->e, &pkt, rx40, (uint32_t)(1000.0 + t_rx * 1000.0), sink_cb, &f->sink);
    CHECK_EQ(ST(f, timeIsGood), time_before + 1);
    CHECK_EQ(f->sink.count, before + (variant == 0 ? 1 : 0));
    if (variant == 0) {
      CHECK_NEAR(f->sink.m[before].distanceDiff, sim_expected(&f->w, 0, 1), 4.5 * TICK_M);
    }
  }
}

/* ToFs and positions are valid for 2 s. */
static void test_tof_and_position_expiry(void) {
  for (int variant = 0; variant < 2; variant++) {
    fixture_t *f = setup(2, TdoaEngineMatchingAlgorithmRandom);
    double t = 0.0;
    for (int k = 0; k < 400; k++, t += 0.01) {  /* 4 s, each anchor at 50 Hz */
      if (k == 20) {
        /* From 0.2 s: no more ToFs (variant 0) or no more positions (variant 1). */
        if (variant == 0) {
          f->w.send_tof = false;
        } else {
          f->w.send_position = false;
        }
      }
      step(f, k % 2, t, false);
    }
    /* The last ToF/position arrived at 0.19 s (A1) and 0.18 s (A0); both expire 2 s later. */
    const double last = f->sink.count > 0 ? f->sink.t_s[f->sink.count - 1] : -1.0;
    CHECK(last > 2.15 && last < 2.2);
    CHECK(ST(f, timeIsGood) > 390);
    if (variant == 0) {
      CHECK_EQ(ST(f, suitableDataFound), ST(f, packetsToEstimator));      /* no ToF, no match */
    } else {
      CHECK(ST(f, suitableDataFound) > ST(f, packetsToEstimator) + 150);  /* matches continue, enqueue stops */
    }
  }
}

/* 16 slots: the 17th anchor replaces the least recently updated one. */
static void test_slot_replacement(void) {
  fixture_t *f = setup(2, TdoaEngineMatchingAlgorithmRandom);
  uwb_tdoa3_t pkt;
  memset(&pkt, 0, sizeof pkt);
  uint32_t now = 100;
  for (int id = 10; id < 27; id++, now += 10) {
    pkt.anchor_id = (uint8_t)id;
    uwb_tag_process(&f->e, &pkt, 1000u + now, now, NULL, NULL);
  }
  CHECK_EQ(ST(f, contextMissCount), 17);
  CHECK_EQ(SLOT(f, 0).id, 26);  /* anchor 10 was the oldest */
  pkt.anchor_id = 10;
  uwb_tag_process(&f->e, &pkt, 5000u, now, NULL, NULL);
  CHECK_EQ(ST(f, contextMissCount), 18);
  CHECK_EQ(SLOT(f, 1).id, 10);  /* now anchor 11 was the oldest */
  pkt.anchor_id = 12;
  uwb_tag_process(&f->e, &pkt, 6000u, now + 1u, NULL, NULL);
  CHECK_EQ(ST(f, contextHitCount), 1);

  /* A looked-up remote id creates a slot without counting a hit or miss. */
  f = setup(2, TdoaEngineMatchingAlgorithmRandom);
  step(f, 1, 0.0, true);  /* A0 hears A1; the tag does not */
  for (int k = 0; k < 4; k++) {
    step(f, 0, 0.01 + 0.02 * k, false);  /* A0 reports A1 */
  }
  CHECK_EQ(ST(f, contextMissCount), 1);
  CHECK(SLOT(f, 1).isInitialized && SLOT(f, 1).id == 1);
  CHECK_EQ(f->sink.count, 0);
}

/* Both wraps at once, on hand-built packets: the tag stamps cross 2^40 and the anchor's 2^32. */
static void test_wrap_arithmetic(void) {
  fixture_t *f = setup(1, TdoaEngineMatchingAlgorithmRandom);
  uwb_tdoa3_t p;
  memset(&p, 0, sizeof p);
  p.anchor_id = 1;
  const uint64_t period = 1277952; /* 20 us in ticks, equal in both clocks */
  const uint64_t rx0 = 0xFFFFFFFFFFull - 100u - 2u * period;
  const uint32_t tx0 = 0xFFFFFFFFu - 50u - 2u * (uint32_t)period;
  for (unsigned k = 0; k < 4; k++) {
    p.seq = (uint8_t)k;
    p.tx_time = tx0 + (uint32_t)(k * period);
    uwb_tag_process(&f->e, &p, (rx0 + k * period) & UWB_TS_MASK40, 10u + k, NULL, NULL);
  }
  CHECK_EQ(ST(f, timeIsGood), 2);
  CHECK_NEAR(SLOT(f, 0).clockCorrectionStorage.clockCorrection, 1.0, 1e-12);
  CHECK(SLOT(f, 0).rxTime < 0x1000000);  /* the last stamp is past the 40-bit wrap */
}

/* calcTDoA keeps the tag's int64: the TDoA in ticks is truncated toward zero. Hand-built: anchor 1
 * (An) runs 3 ppm slow against the tag, so cc = 1.000003; with delta = 500000 An ticks and an
 * arrival gap of 500000 tag ticks, TDoA = 500000 - 500001.5 = -1.5 ticks -> -1 tick. */
typedef enum { CASE_VALID, CASE_ZERO_REMOTE_RX, CASE_ZERO_TOF } tdoa_case_t;

static int tdoa_truncation_case(tdoa_case_t variant) {
  fixture_t *f = setup(1, TdoaEngineMatchingAlgorithmRandom);
  uwb_tdoa3_t an;
  uwb_tdoa3_t ar;
  memset(&an, 0, sizeof an);
  memset(&ar, 0, sizeof ar);
  an.anchor_id = 1;
  an.has_position = true;
  an.position[0] = 4.0f;
  ar.anchor_id = 0;
  ar.seq = 5;
  ar.has_position = true;
  const uint64_t rx_an0 = 7000000u;
  const uint32_t tx_an0 = 9000000u;
  uint32_t now = 100;
  for (unsigned k = 0; k < 2; k++) {
    an.seq = (uint8_t)k;
    an.tx_time = tx_an0 + k * 1000000u;
    if (k == 1) {  /* an earlier ToF for Ar, without an RX stamp (0: not stored) */
      an.remote_count = 1;
      an.remotes[0].id = 0;
      an.remotes[0].has_tof = true;
      an.remotes[0].tof = 40000u;
    }
    uwb_tag_process(&f->e, &an, rx_an0 + k * 1000003u, now++, sink_cb, &f->sink);
  }
  const uint64_t rx_an2 = rx_an0 + 2u * 1000003u;
  uwb_tag_process(&f->e, &ar, rx_an2 - 500000u, now++, sink_cb, &f->sink);
  an.seq = 2;
  an.tx_time = tx_an0 + 2u * 1000000u;
  an.remote_count = 1;
  an.remotes[0].id = 0;
  an.remotes[0].seq = 5;
  an.remotes[0].has_tof = true;
  an.remotes[0].tof = 40000u;
  an.remotes[0].rx_time = an.tx_time - (500000u - 40000u);
  if (variant == CASE_ZERO_REMOTE_RX) {
    an.remotes[0].rx_time = 0u;
  } else if (variant == CASE_ZERO_TOF) {
    an.remotes[0].tof = 0u;
  }
  uwb_tag_process(&f->e, &an, rx_an2, now, sink_cb, &f->sink);
  CHECK_EQ(ST(f, timeIsGood), 1);
  if (f->sink.count == 1) {
    CHECK(f->sink.m[0].distanceDiff == (float)(-1.0 * TICK_M));
  }
  return f->sink.count;
}

static void test_tdoa_truncation(void) {
  CHECK_EQ(tdoa_truncation_case(CASE_VALID), 1);
  /* A remote RX stamp of 0 is not stored: no candidate, no match. */
  CHECK_EQ(tdoa_truncation_case(CASE_ZERO_REMOTE_RX), 0);
  /* A ToF of 0 is not stored either: the earlier ToF stays and still matches. */
  CHECK_EQ(tdoa_truncation_case(CASE_ZERO_TOF), 1);
}

/* A stored stamp of 0 (tag RX or anchor TX) means "no previous packet": no candidate. */
static void test_zero_stamps(void) {
  for (int which = 0; which < 2; which++) {
    fixture_t *f = setup(1, TdoaEngineMatchingAlgorithmRandom);
    uwb_tdoa3_t p;
    memset(&p, 0, sizeof p);
    for (unsigned k = 0; k < 4; k++) {
      p.seq = (uint8_t)k;
      p.tx_time = (which == 0 ? 0u : 5000u) + k * 1000000u;
      const uint64_t rx = (which == 1 ? 0u : 7000u) + k * 1000002u;
      uwb_tag_process(&f->e, &p, rx, 10u * k, NULL, NULL);
      /* Without the zero check the second packet would already give the reference and the
       * third the first reliable sample. */
      CHECK_EQ(ST(f, timeIsGood), k == 3 ? 1 : 0);
    }
  }
}

/* Ties in the last update time: "youngest" keeps the first candidate in table order, and slot
 * replacement takes the first of the oldest slots. */
static void test_ties(void) {
  fixture_t *f = setup(3, TdoaEngineMatchingAlgorithmYoungest);
  for (int cycle = 0; cycle < 6; cycle++) {
    const double t0 = 0.015 * cycle;
    step(f, 0, t0, false);
    step(f, 1, t0 + 0.0003, false);  /* the same millisecond as A0 */
    step(f, 2, t0 + 0.005, false);
  }
  int an2 = 0;
  for (int i = 0; i < f->sink.count; i++) {
    if (f->sink.m[i].anchorIds[1] == 2) {
      CHECK_EQ(f->sink.m[i].anchorIds[0], 0);
      an2++;
    }
  }
  CHECK(an2 >= 3);

  f = setup(1, TdoaEngineMatchingAlgorithmRandom);
  uwb_tdoa3_t pkt;
  memset(&pkt, 0, sizeof pkt);
  for (int id = 0; id < 16; id++) {
    pkt.anchor_id = (uint8_t)(100 + id);
    uwb_tag_process(&f->e, &pkt, 1000u, 50u, NULL, NULL);  /* all at 50 ms */
  }
  pkt.anchor_id = 200;
  uwb_tag_process(&f->e, &pkt, 2000u, 60u, NULL, NULL);
  CHECK_EQ(SLOT(f, 0).id, 200);
  CHECK_EQ(SLOT(f, 15).id, 115);
}

static void test_match_none(void) {
  fixture_t *f = setup(3, TdoaEngineMatchingAlgorithmNone);
  for (int k = 0; k < 30; k++) {
    step(f, k % 3, 0.005 * k, false);
  }
  CHECK(ST(f, timeIsGood) > 0);
  CHECK_EQ(ST(f, suitableDataFound), 0);
  uwb_tag_count_rx(&f->e);
  CHECK_EQ(ST(f, packetsReceived), 31);
}

int main(int argc, char **argv) {
  (void)argc;
  test_cc_candidate();
  test_cc_gate_bucket_fallback();
  test_three_packets_before_reliable();
  test_geometry(TdoaEngineMatchingAlgorithmRandom);
  test_geometry(TdoaEngineMatchingAlgorithmYoungest);
  test_random_offset();
  test_seq_matching();
  test_remote_rx_expiry();
  test_tof_and_position_expiry();
  test_slot_replacement();
  test_wrap_arithmetic();
  test_tdoa_truncation();
  test_zero_stamps();
  test_ties();
  test_match_none();
  return check_summary(argv[0]);
}
