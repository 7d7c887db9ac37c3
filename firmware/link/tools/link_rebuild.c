/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The DUT's link receiver as a filter, for the bench's round-trip tests (tests/hil/test_link_compact.py):
 * stdin is records [n][n bytes of one bench-to-DUT app-channel payload]; stdout gets, per packet
 * result, 'F' [len u8][frame][rx_ticks u40][dt_us u24] for a rebuilt UWB frame and
 * 'E' [code][rx_type][expected][rx_seq] for an error. Other messages are skipped. */
#include <stdint.h>
#include <stdio.h>

#include "link_le.h"
#include "linkframe.h"

static link_rx_t rx;

int main(void)
{
  uint8_t pkt[256];
  int n;
  link_rx_init(&rx);
  while ((n = getchar()) != EOF) {
    if (fread(pkt, 1, (size_t)n, stdin) != (size_t)n) {
      return 1;
    }
    link_rx_result_t res;
    link_rx_feed(&rx, pkt, (size_t)n, &res);
    for (uint8_t k = 0; k < res.nerr; k++) {
      const link_err_t *e = &res.err[k];
      uint8_t rec[5] = {'E', e->code, e->rx_type, e->expected, e->rx_seq};
      fwrite(rec, 1, sizeof(rec), stdout);
    }
    if (res.has_msg && res.msg.kind == LINK_MSG_UWB) {
      uint8_t stamp[8];
      putchar('F');
      putchar((int)res.msg.len);
      fwrite(res.msg.data, 1, res.msg.len, stdout);
      link_le_put(stamp, res.msg.rx_ticks, 5);
      link_le_put(stamp + 5, res.msg.dt_us, 3);
      fwrite(stamp, 1, sizeof(stamp), stdout);
    }
  }
  return fflush(stdout) == 0 ? 0 : 1;
}
