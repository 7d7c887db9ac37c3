/* SPDX-License-Identifier: GPL-3.0-or-later */
/* libFuzzer target: the fake DW1000's SPI side and its bench side in any order.
 * Input: records [op][n][n bytes]. op & 7: 0 an exchange of the n bytes starting a
 * transaction, 1 one continuing it, 4 inject the n bytes as a frame (its time: their first five,
 * little-endian), 5 set the time to them; 2 chip select high, 3 chip select low, 6 take the
 * transmitted frame with cap n (these three take no bytes); others: no-op.
 * Checked: no crash or sanitizer finding; the state stays bounded (tx_len, header length),
 * every frame taken fits FAKE_DW1000_FRAME_MAX, and DEV_ID, SYS_STATUS.IRQS and SYS_TIME
 * answer as the model says between transactions. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fake_dw1000.h"

static void check(int ok)
{
  if (!ok) {
    __builtin_trap();
  }
}

static uint64_t le40(const uint8_t *p, size_t n)
{
  uint64_t v = 0;
  for (size_t i = 0; i < n && i < 5; i++) {
    v |= (uint64_t)p[i] << (8u * i);
  }
  return v;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* The model's own answers, each through a transaction of its own (so only between the
 * input's transactions: after a chip select high, and at the end). */
static void verify(fake_dw1000_t *d)
{
  uint8_t q[1 + 4] = {0x00};
  uint8_t a[sizeof q];
  fake_dw1000_spi(d, q, a, sizeof q, true);
  fake_dw1000_cs(d, false);
  check(le40(a + 1, 4) == FAKE_DW1000_DEV_ID);
  uint8_t st[1 + 5] = {0x0F};
  uint8_t s[sizeof st];
  fake_dw1000_spi(d, st, s, sizeof st, true);
  fake_dw1000_cs(d, false);
  check(((s[1] & 1u) != 0) == fake_dw1000_irq(d));
  uint8_t tm[1 + 5] = {0x06};
  uint8_t t5[sizeof tm];
  fake_dw1000_spi(d, tm, t5, sizeof tm, true);
  fake_dw1000_cs(d, false);
  check(le40(t5 + 1, 5) == (d->sys_ticks & ~(uint64_t)0x1FF));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  static fake_dw1000_t d;
  uint8_t rx[256];
  uint8_t out[FAKE_DW1000_FRAME_MAX];
  fake_dw1000_init(&d);
  size_t i = 0;
  while (i + 2 <= size) {
    uint8_t op = data[i] & 7u;
    size_t n = data[i + 1];
    i += 2;
    const uint8_t *p = data + i;
    if (op != 2 && op != 3 && op != 6) {
      if (n > size - i) {
        n = size - i;
      }
      i += n;
    }
    switch (op) {
    case 0:
    case 1:
      fake_dw1000_spi(&d, p, rx, n, op == 0);
      break;
    case 2:
      fake_dw1000_cs(&d, false);
      verify(&d);
      break;
    case 3:
      fake_dw1000_cs(&d, true);
      break;
    case 4:
      (void)fake_dw1000_inject_rx(&d, p, n, le40(p, n));
      break;
    case 5:
      fake_dw1000_set_time(&d, le40(p, n) | ((uint64_t)n << 40));
      break;
    case 6: {
      uint64_t t = 0;
      size_t got = fake_dw1000_take_tx(&d, out, n, &t);
      check(got <= n && got <= FAKE_DW1000_FRAME_MAX);
      check(t <= FAKE_DW1000_TIME_MASK);
      break;
    }
    default:
      break;
    }
    check(d.tx_len <= FAKE_DW1000_FRAME_MAX);
    check(d.hdr_len <= 3 && d.hdr_need <= 3);
    check(d.sys_ticks <= FAKE_DW1000_TIME_MASK);
  }
  verify(&d);
  return 0;
}
