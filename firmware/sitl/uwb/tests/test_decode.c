/* SPDX-License-Identifier: GPL-3.0-or-later */
/* TDoA3 decoder: golden vectors written by hand from docs/lps_tdoa3.md §1, §2.1 and §6.1. */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "tdoa3_decode.h"

/* Anchor MAC header of anchor 3: FCF 0xDC41, seq 0, PAN 0, dest broadcast, src 0xBCCF000000000003. */
#define ANCHOR3_MAC_HEADER                                                                    \
  0x41, 0xDC,                                     /* FCF 0xDC41 */                            \
  0x00,                                           /* seq (never written by anchors) */        \
  0x00, 0x00,                                     /* PAN 0 */                                 \
  0xFF, 0x00, 0x00, 0x00, 0x00, 0x00, 0xCF, 0xBC, /* dest 0xBCCF0000000000FF */               \
  0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0xCF, 0xBC  /* src 0xBCCF000000000003 */

/* 8 remotes mixing 6- and 8-byte entries, then the LPP anchor position. */
static const uint8_t golden8[] = {
  ANCHOR3_MAC_HEADER,
  0x30,                   /* type TDoA3 */
  0x2A,                   /* seq 42 */
  0x78, 0x56, 0x34, 0x12, /* txTimeStamp 0x12345678 */
  0x08,                   /* remoteCount 8 */
  0x00, 0x85, 0x11, 0x22, 0x33, 0x44, 0x10, 0x81, /* r0: id 0, hasDistance + seq 5, rx 0x44332211, tof 33040 */
  0x01, 0x06, 0x01, 0x00, 0x00, 0x00,             /* r1: id 1, seq 6, rx 1 */
  0x02, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, /* r2: id 2, hasDistance + seq 127, rx 0xFFFFFFFF, tof 65535 */
  0x04, 0x00, 0x00, 0x00, 0x00, 0x00,             /* r3: id 4, seq 0, rx 0 */
  0x05, 0x80, 0x78, 0x56, 0x34, 0x12, 0x00, 0x00, /* r4: id 5, hasDistance + seq 0, rx 0x12345678, tof 0 */
  0x06, 0x7F, 0xEF, 0xBE, 0xAD, 0xDE,             /* r5: id 6, seq 127, rx 0xDEADBEEF */
  0x07, 0x81, 0x01, 0x02, 0x03, 0x04, 0x34, 0x12, /* r6: id 7, hasDistance + seq 1, rx 0x04030201, tof 0x1234 */
  0x09, 0x03, 0x00, 0x00, 0x00, 0x80,             /* r7: id 9, seq 3, rx 0x80000000 */
  0xF0, 0x01,             /* LPP short packet, anchor position */
  0x00, 0x00, 0xC0, 0x3F, /* x = 1.5f */
  0x00, 0x00, 0x10, 0xC0, /* y = -2.25f */
  0x00, 0x00, 0x40, 0x40, /* z = 3.0f */
};
#define GOLDEN8_RANGE_END (21u + 7u + 4u * 8u + 4u * 6u) /* 84: where the LPP starts */

/* 0 remotes, no LPP. */
static const uint8_t golden0[] = {
  ANCHOR3_MAC_HEADER,
  0x30, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, /* type, seq 1, tx 0, remoteCount 0 */
};

/* The thesis P2P frame (docs/lps_tdoa3.md §6.1): zero FCF/seq/PAN/dest, source `26 CF 00..`,
 * F1 F1 + 3 floats. */
static const uint8_t p2p[] = {
  0x00, 0x00, 0x00, 0x00, 0x00,                   /* FCF, seq, PAN: all zero */
  0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, /* dest: zero */
  0x26, 0xCF, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, /* src 0xCF26 */
  0xF1, 0xF1,                                     /* SHORT_P2P, 0xF1 */
  0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0x40, 0x00, 0x00, 0xC0, 0x3F, /* 1.0, 2.0, 1.5 */
};

/* Decode a copy of frame[0..len) that lives in a heap block of exactly len bytes, so that ASan
 * catches any read past the end. */
static int decode_exact(const uint8_t *frame, size_t len, uwb_tdoa3_t *out) {
  uint8_t *copy = malloc(len > 0u ? len : 1u);
  if (copy == NULL) {
    return 1;
  }
  memcpy(copy, frame, len);
  const int rc = uwb_tdoa3_decode(copy, len, out);
  free(copy);
  return rc;
}

static void test_golden8(void) {
  uwb_tdoa3_t p;
  CHECK_EQ(sizeof golden8, 98);
  CHECK_EQ(decode_exact(golden8, sizeof golden8, &p), UWB_TDOA3_OK);
  CHECK_EQ(p.anchor_id, 3);
  CHECK_EQ(p.seq, 42);
  CHECK_EQ(p.tx_time, 0x12345678u);
  CHECK_EQ(p.remote_count, 8);
  static const struct { uint8_t id, seq; uint32_t rx; bool has_tof; uint16_t tof; } want[8] = {
    {0, 5, 0x44332211u, true, 33040u}, {1, 6, 1u, false, 0u},
    {2, 127, 0xFFFFFFFFu, true, 65535u}, {4, 0, 0u, false, 0u},
    {5, 0, 0x12345678u, true, 0u}, {6, 127, 0xDEADBEEFu, false, 0u},
    {7, 1, 0x04030201u, true, 0x1234u}, {9, 3, 0x80000000u, false, 0u},
  };
  for (int i = 0; i < 8; i++) {
    CHECK_EQ(p.remotes[i].id, want[i].id);
    CHECK_EQ(p.remotes[i].seq, want[i].seq);
    CHECK_EQ(p.remotes[i].rx_time, want[i].rx);
    CHECK_EQ(p.remotes[i].has_tof, want[i].has_tof);
    CHECK_EQ(p.remotes[i].tof, want[i].tof);
  }
  CHECK(p.has_position);
  CHECK(p.position[0] == 1.5f && p.position[1] == -2.25f && p.position[2] == 3.0f);
}

static void test_golden0(void) {
  uwb_tdoa3_t p;
  CHECK_EQ(decode_exact(golden0, sizeof golden0, &p), UWB_TDOA3_OK);
  CHECK_EQ(p.anchor_id, 3);
  CHECK_EQ(p.seq, 1);
  CHECK_EQ(p.tx_time, 0u);
  CHECK_EQ(p.remote_count, 0);
  CHECK(!p.has_position);

  /* 0 remotes followed directly by the LPP position. */
  uint8_t with_lpp[sizeof golden0 + 14];
  memcpy(with_lpp, golden0, sizeof golden0);
  memcpy(&with_lpp[sizeof golden0], &golden8[GOLDEN8_RANGE_END], 14);
  CHECK_EQ(decode_exact(with_lpp, sizeof with_lpp, &p), UWB_TDOA3_OK);
  CHECK_EQ(p.remote_count, 0);
  CHECK(p.has_position && p.position[1] == -2.25f);
}

/* Every prefix of the golden frame is an error, except the one that ends exactly after the
 * remote entries: that is a valid packet without a position. */
static void test_truncation(void) {
  uwb_tdoa3_t p;
  for (size_t len = 0; len < sizeof golden8; len++) {
    const int rc = decode_exact(golden8, len, &p);
    if (len == GOLDEN8_RANGE_END) {
      CHECK_EQ(rc, UWB_TDOA3_OK);
      CHECK(!p.has_position);
      CHECK_EQ(p.remote_count, 8);
    } else if (len < UWB_MAC_HEADER_LEN + 1u) {
      CHECK_EQ(rc, UWB_TDOA3_ERR_MAC_HEADER);
    } else if (len < UWB_MAC_HEADER_LEN + 7u) {
      CHECK_EQ(rc, UWB_TDOA3_ERR_HEADER);
    } else if (len < GOLDEN8_RANGE_END) {
      CHECK_EQ(rc, UWB_TDOA3_ERR_REMOTES);
    } else if (len == GOLDEN8_RANGE_END + 1u) {
      CHECK_EQ(rc, UWB_TDOA3_ERR_LPP_TYPE);
    } else {
      CHECK_EQ(rc, UWB_TDOA3_ERR_LPP_POSITION);
    }
  }
  /* The failing entry's index: a cut inside r5 (entries r0..r4 = 8+6+8+6+8 = 36 bytes) reports 5. */
  CHECK_EQ(decode_exact(golden8, 21u + 7u + 36u + 3u, &p), UWB_TDOA3_ERR_REMOTES);
  CHECK_EQ(p.remote_count, 5);
  /* A cut inside the ToF of r0 (6 of its 8 bytes present). */
  CHECK_EQ(decode_exact(golden8, 21u + 7u + 6u, &p), UWB_TDOA3_ERR_REMOTES);
  CHECK_EQ(p.remote_count, 0);
}

static void test_remote_count_lying(void) {
  uwb_tdoa3_t p;
  uint8_t f[sizeof golden8];
  /* Without the LPP, one more entry than present, and the maximum count: both errors. */
  memcpy(f, golden8, GOLDEN8_RANGE_END);
  f[27] = 9;
  CHECK_EQ(decode_exact(f, GOLDEN8_RANGE_END, &p), UWB_TDOA3_ERR_REMOTES);
  CHECK_EQ(p.remote_count, 8);
  f[27] = 255;
  CHECK_EQ(decode_exact(f, GOLDEN8_RANGE_END, &p), UWB_TDOA3_ERR_REMOTES);
  /* Fewer than present: the rest is trailing data the tag ignores (no 0xF0 at r7's first byte). */
  f[27] = 7;
  CHECK_EQ(decode_exact(f, GOLDEN8_RANGE_END, &p), UWB_TDOA3_OK);
  CHECK_EQ(p.remote_count, 7);
  CHECK(!p.has_position);
  /* With the LPP, count 9 reads the LPP bytes as a 6-byte entry, exactly as the tag walks it, and
   * the remaining 8 bytes do not start with 0xF0: no position. */
  memcpy(f, golden8, sizeof golden8);
  f[27] = 9;
  CHECK_EQ(decode_exact(f, sizeof golden8, &p), UWB_TDOA3_OK);
  CHECK_EQ(p.remote_count, 9);
  CHECK_EQ(p.remotes[8].id, 0xF0);
  CHECK(!p.has_position);
  /* The largest count that can fit a maximal frame: 16 short entries (125 bytes). */
  uint8_t big[UWB_FRAME_MAX_LEN];
  memset(big, 0, sizeof big);
  memcpy(big, golden0, sizeof golden0);
  big[27] = UWB_TDOA3_MAX_REMOTES;
  CHECK_EQ(decode_exact(big, 21u + 7u + 6u * UWB_TDOA3_MAX_REMOTES, &p), UWB_TDOA3_OK);
  CHECK_EQ(p.remote_count, UWB_TDOA3_MAX_REMOTES);
  big[27] = UWB_TDOA3_MAX_REMOTES + 1u;
  CHECK_EQ(decode_exact(big, sizeof big, &p), UWB_TDOA3_ERR_REMOTES);
}

static void test_not_tdoa3(void) {
  uwb_tdoa3_t p;
  CHECK_EQ(sizeof p2p, 35);
  CHECK_EQ(decode_exact(p2p, sizeof p2p, &p), UWB_TDOA3_ERR_TYPE);
  uint8_t f[sizeof golden0];
  memcpy(f, golden0, sizeof f);
  f[21] = 0x22; /* TDoA2 */
  CHECK_EQ(decode_exact(f, sizeof f, &p), UWB_TDOA3_ERR_TYPE);
  f[21] = 0xF0; /* stand-alone LPP */
  CHECK_EQ(decode_exact(f, sizeof f, &p), UWB_TDOA3_ERR_TYPE);
  CHECK_EQ(uwb_tdoa3_decode(NULL, 10, &p), UWB_TDOA3_ERR_ARG);
  CHECK_EQ(uwb_tdoa3_decode(golden0, sizeof golden0, NULL), UWB_TDOA3_ERR_ARG);
}

static void test_lpp_variants(void) {
  uwb_tdoa3_t p;
  uint8_t f[sizeof golden8 + 4];
  memcpy(f, golden8, sizeof golden8);
  /* Trailing bytes after the position: the tag does not check the LPP length. */
  memset(&f[sizeof golden8], 0xAA, 4);
  CHECK_EQ(decode_exact(f, sizeof f, &p), UWB_TDOA3_OK);
  CHECK(p.has_position && p.position[2] == 3.0f);
  /* Another LPP type or another header byte: ignored. */
  f[GOLDEN8_RANGE_END + 1u] = 0x03;
  CHECK_EQ(decode_exact(f, sizeof golden8, &p), UWB_TDOA3_OK);
  CHECK(!p.has_position);
  f[GOLDEN8_RANGE_END + 1u] = 0x01;
  f[GOLDEN8_RANGE_END] = 0x00;
  CHECK_EQ(decode_exact(f, sizeof golden8, &p), UWB_TDOA3_OK);
  CHECK(!p.has_position);
  /* A NaN coordinate (0x7FC00000 in x). */
  memcpy(f, golden8, sizeof golden8);
  f[GOLDEN8_RANGE_END + 2u] = 0x00;
  f[GOLDEN8_RANGE_END + 3u] = 0x00;
  f[GOLDEN8_RANGE_END + 4u] = 0xC0;
  f[GOLDEN8_RANGE_END + 5u] = 0x7F;
  CHECK_EQ(decode_exact(f, sizeof golden8, &p), UWB_TDOA3_ERR_LPP_POSITION);
  /* Finite but beyond 10 km: -4.25e37 in y (0xFE000000), as fuzz_tdoa3 found; 1e4 m passes. */
  memcpy(f, golden8, sizeof golden8);
  const uint8_t huge[4] = {0x00, 0x00, 0x00, 0xFE};
  memcpy(&f[GOLDEN8_RANGE_END + 6u], huge, sizeof huge);
  CHECK_EQ(decode_exact(f, sizeof golden8, &p), UWB_TDOA3_ERR_LPP_POSITION);
  const float limit = UWB_MAX_ANCHOR_COORD;
  memcpy(&f[GOLDEN8_RANGE_END + 6u], &limit, sizeof limit);
  CHECK_EQ(decode_exact(f, sizeof golden8, &p), UWB_TDOA3_OK);
  CHECK(p.position[1] == UWB_MAX_ANCHOR_COORD);
}

static void test_length_limit(void) {
  uwb_tdoa3_t p;
  uint8_t f[UWB_FRAME_MAX_LEN + 1u];
  memset(f, 0, sizeof f);
  memcpy(f, golden8, sizeof golden8);
  CHECK_EQ(decode_exact(f, UWB_FRAME_MAX_LEN, &p), UWB_TDOA3_OK);
  CHECK_EQ(decode_exact(f, UWB_FRAME_MAX_LEN + 1u, &p), UWB_TDOA3_ERR_FRAME_LEN);
}

static void test_strerror(void) {
  CHECK(strcmp(uwb_tdoa3_strerror(UWB_TDOA3_ERR_REMOTES), "tdoa3.remotes") == 0);
  CHECK(strcmp(uwb_tdoa3_strerror(UWB_TDOA3_ERR_TYPE), "tdoa3.type") == 0);
  CHECK(strcmp(uwb_tdoa3_strerror(UWB_TDOA3_ERR_LPP_POSITION), "tdoa3.lpp.position") == 0);
  CHECK(strcmp(uwb_tdoa3_strerror(UWB_TDOA3_OK), "ok") == 0);
  CHECK(strcmp(uwb_tdoa3_strerror(-99), "unknown") == 0);
}

int main(int argc, char **argv) {
  (void)argc;
  test_golden8();
  test_golden0();
  test_truncation();
  test_remote_count_lying();
  test_not_tdoa3();
  test_lpp_variants();
  test_length_limit();
  test_strerror();
  return check_summary(argv[0]);
}
