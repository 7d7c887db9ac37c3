/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * uwb-replay: run recorded receptions through the UWB stack's decoder and the tag's receive path
 * on Bitcraze's TDoA engine (tdoa3_tag.h), as cf-sitl does.
 *
 *   uwb-replay [--match random|youngest|none] < stream
 *
 * Input, one reception per line: "<rx_ticks40 decimal> <now_ms decimal> <frame hex>" (frame =
 * MAC header + payload, no FCS). Empty lines are skipped.
 * Output:
 *   meas <line> <Ar> <An> <distance_diff %.9g>   for every measurement, in order
 *   drop <line> <field>                           for a malformed TDoA3 frame (decoder error)
 *   stats stRx=... stEst=... stTime=... stFound=... stCc=... stHit=... stMiss=... dropped=... other=...
 * Frames that are not TDoA3 (P2P 0xF1, TDoA2, LPP, ...) count in stRx and "other", as on the tag.
 * A malformed input line is reported on stderr with its line number and field, exit status 2.
 */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tdoa3_decode.h"
#include "tdoa3_tag.h"

#define MAX_FRAME_BYTES 256u
#define MAX_LINE (48u + 2u * MAX_FRAME_BYTES)

typedef struct {
  unsigned long line;
} replay_ctx_t;

static void print_meas(void *ctx, const tdoaMeasurement_t *m) {
  const replay_ctx_t *c = ctx;
  printf("meas %lu %u %u %.9g\n", c->line, (unsigned)m->anchorIds[0], (unsigned)m->anchorIds[1],
         (double)m->distanceDiff);
}

static int fail(unsigned long line, const char *field, const char *reason) {
  fprintf(stderr, "uwb-replay: line %lu: %s: %s\n", line, field, reason);
  return 2;
}

static int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

/* Parse a decimal field ending in a space; advances *p. */
static int parse_decimal(char **p, uint64_t max, uint64_t *value) {
  if (**p < '0' || **p > '9') {
    return -1;
  }
  errno = 0;
  char *end;
  const unsigned long long v = strtoull(*p, &end, 10);
  if (errno != 0 || *end != ' ' || v > max) {
    return -1;
  }
  *value = v;
  *p = end + 1;
  return 0;
}

static int parse_match(int argc, char **argv, tdoaEngineMatchingAlgorithm_t *algo) {
  *algo = TdoaEngineMatchingAlgorithmRandom;
  if (argc == 1) {
    return 0;
  }
  if (argc != 3 || strcmp(argv[1], "--match") != 0) {
    return -1;
  }
  if (strcmp(argv[2], "random") == 0) {
    *algo = TdoaEngineMatchingAlgorithmRandom;
  } else if (strcmp(argv[2], "youngest") == 0) {
    *algo = TdoaEngineMatchingAlgorithmYoungest;
  } else if (strcmp(argv[2], "none") == 0) {
    *algo = TdoaEngineMatchingAlgorithmNone;
  } else {
    return -1;
  }
  return 0;
}

int main(int argc, char **argv) {
  tdoaEngineMatchingAlgorithm_t algo;
  if (parse_match(argc, argv, &algo) != 0) {
    fprintf(stderr, "usage: uwb-replay [--match random|youngest|none] < stream\n");
    return 2;
  }
  static uwb_tag_t tag;
  uwb_tag_init(&tag, 0, algo);
  static char buf[MAX_LINE + 2u];
  static uint8_t frame[MAX_FRAME_BYTES];
  replay_ctx_t ctx = {0};
  unsigned long dropped = 0;
  unsigned long other = 0;

  while (fgets(buf, sizeof buf, stdin) != NULL) {
    ctx.line++;
    size_t n = strlen(buf);
    if (n > 0u && buf[n - 1u] == '\n') {
      buf[--n] = '\0';
    } else if (!feof(stdin)) {
      return fail(ctx.line, "line", "longer than the longest frame allows");
    }
    if (n > 0u && buf[n - 1u] == '\r') {
      buf[--n] = '\0';
    }
    if (n == 0u) {
      continue;
    }
    char *p = buf;
    uint64_t rx_ticks;
    uint64_t now_ms;
    if (parse_decimal(&p, UWB_TS_MASK40, &rx_ticks) != 0) {
      return fail(ctx.line, "rx_ticks40", "expected a decimal 40-bit tick count and a space");
    }
    if (parse_decimal(&p, UINT32_MAX, &now_ms) != 0) {
      return fail(ctx.line, "now_ms", "expected a decimal uint32 millisecond time and a space");
    }
    const size_t hex_len = strlen(p);
    if (hex_len == 0u || hex_len % 2u != 0u || hex_len / 2u > MAX_FRAME_BYTES) {
      return fail(ctx.line, "frame", "expected an even number of hex digits (at most 256 bytes)");
    }
    for (size_t i = 0; i < hex_len / 2u; i++) {
      const int hi = hex_value(p[2u * i]);
      const int lo = hex_value(p[2u * i + 1u]);
      if (hi < 0 || lo < 0) {
        return fail(ctx.line, "frame", "not a hex digit");
      }
      frame[i] = (uint8_t)(hi * 16 + lo);
    }

    uwb_tdoa3_t pkt;
    const int rc = uwb_tdoa3_decode(frame, hex_len / 2u, &pkt);
    if (rc == UWB_TDOA3_OK) {
      uwb_tag_process(&tag, &pkt, rx_ticks, (uint32_t)now_ms, print_meas, &ctx);
    } else {
      uwb_tag_count_rx(&tag);
      if (rc == UWB_TDOA3_ERR_TYPE) {
        other++;
      } else {
        dropped++;
        printf("drop %lu %s\n", ctx.line, uwb_tdoa3_strerror(rc));
      }
    }
  }
  if (ferror(stdin)) {
    return fail(ctx.line, "stdin", "read error");
  }
  const tdoaStats_t *s = &tag.engine.stats;
  printf("stats stRx=%" PRIu32 " stEst=%" PRIu32 " stTime=%" PRIu32 " stFound=%" PRIu32
         " stCc=%" PRIu32 " stHit=%" PRIu32 " stMiss=%" PRIu32 " dropped=%lu other=%lu\n",
         s->packetsReceived.rateCounter.count, s->packetsToEstimator.rateCounter.count,
         s->timeIsGood.rateCounter.count, s->suitableDataFound.rateCounter.count,
         s->clockCorrectionCount.rateCounter.count, s->contextHitCount.rateCounter.count,
         s->contextMissCount.rateCounter.count, dropped, other);
  return 0;
}
