/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The fake DW1000 under Bitcraze's own libdw1000 (built from the pinned crazyflie-firmware):
 * the start-up locodeck.c's dwm1000Init makes, the receive path of lpsTdoa3Tag.c's rxcallback
 * (locodeck.c -> libdw1000 -> the tag; docs/crazyflie.md §3), transmissions immediate and delayed,
 * and raw SPI abuse. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fake_dw1000.h"
#include "libdw1000.h"

static int failures;

#define CHECK(cond)                                                  \
  do {                                                               \
    if (!(cond)) {                                                   \
      fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond); \
      failures++;                                                    \
    }                                                                \
  } while (0)

/* The deck side, as locodeck.c's spiRead/spiWrite: one spiExchange of header + data while the
 * chip select is low. */
static fake_dw1000_t chip;
static uint8_t spi_tx[196 + 3];
static uint8_t spi_rx[196 + 3];

static void ops_spi_read(dwDevice_t *dev, const void *header, size_t header_len, void *data,
                         size_t data_len)
{
  (void)dev;
  memcpy(spi_tx, header, header_len);
  memset(spi_tx + header_len, 0, data_len);
  fake_dw1000_cs(&chip, true);
  fake_dw1000_spi(&chip, spi_tx, spi_rx, header_len + data_len, true);
  fake_dw1000_cs(&chip, false);
  memcpy(data, spi_rx + header_len, data_len);
}

static void ops_spi_write(dwDevice_t *dev, const void *header, size_t header_len, const void *data,
                          size_t data_len)
{
  (void)dev;
  memcpy(spi_tx, header, header_len);
  memcpy(spi_tx + header_len, data, data_len);
  fake_dw1000_cs(&chip, true);
  fake_dw1000_spi(&chip, spi_tx, spi_rx, header_len + data_len, true);
  fake_dw1000_cs(&chip, false);
}

static void ops_spi_set_speed(dwDevice_t *dev, dwSpiSpeed_t speed)
{
  (void)dev;
  (void)speed;
}

static void ops_delayms(dwDevice_t *dev, unsigned int delay)
{
  (void)dev;
  (void)delay;
}

static dwOps_t ops = {
  .spiRead = ops_spi_read,
  .spiWrite = ops_spi_write,
  .spiSetSpeed = ops_spi_set_speed,
  .delayms = ops_delayms,
};

/* What the callbacks saw: lpsTdoa3Tag.c's rxcallback reads length, data, then timestamp. */
static dwDevice_t dwm;
static unsigned rx_calls, tx_calls;
static unsigned rx_len;
static uint8_t rx_data[FAKE_DW1000_BUFFER_LEN];
static dwTime_t rx_stamp;

static void on_rx(dwDevice_t *dev)
{
  rx_calls++;
  rx_len = dwGetDataLength(dev);
  if (rx_len <= sizeof rx_data) {
    dwGetData(dev, rx_data, rx_len);
  }
  rx_stamp.full = 0;
  dwGetReceiveTimestamp(dev, &rx_stamp);
}

static void on_tx(dwDevice_t *dev)
{
  (void)dev;
  tx_calls++;
}

static void on_other(dwDevice_t *dev)
{
  (void)dev;
}

/* lpsTdoa3Tag.c setRadioInReceiveMode */
static void receive_mode(void)
{
  dwNewReceive(&dwm);
  dwSetDefaults(&dwm);
  dwStartReceive(&dwm);
}

/* locodeck.c dwm1000Init, from dwInit to the checks after dwCommitConfiguration; then the
 * TDoA3 tag's init (receive timeout, commit, receive mode). */
static void start_like_locodeck(void)
{
  fake_dw1000_init(&chip);
  dwInit(&dwm, &ops);
  CHECK(dwConfigure(&dwm) == DW_ERROR_OK);
  CHECK(dwGetDeviceId(&dwm) == FAKE_DW1000_DEV_ID);
  dwEnableAllLeds(&dwm);
  dwTime_t delay = {.full = 0};
  dwSetAntenaDelay(&dwm, delay);
  dwAttachSentHandler(&dwm, on_tx);
  dwAttachReceivedHandler(&dwm, on_rx);
  dwAttachReceiveTimeoutHandler(&dwm, on_other);
  dwAttachReceiveFailedHandler(&dwm, on_other);
  dwNewConfiguration(&dwm);
  dwSetDefaults(&dwm);
  dwEnableMode(&dwm, MODE_SHORTDATA_FAST_ACCURACY);
  dwSetChannel(&dwm, CHANNEL_2);
  dwSetPreambleCode(&dwm, PREAMBLE_CODE_64MHZ_9);
  dwUseSmartPower(&dwm, true);
  dwSetReceiveWaitTimeout(&dwm, 10000);
  dwCommitConfiguration(&dwm);

  uint32_t mask = dwSpiRead32(&dwm, SYS_MASK, NO_SUB);
  CHECK(mask != 0xFFFFFFFFul);
  CHECK(memcmp(&mask, dwm.sysmask, sizeof mask) == 0);
  uint32_t chan = dwSpiRead32(&dwm, CHAN_CTRL, NO_SUB);
  CHECK(memcmp(&chan, dwm.chanctrl, sizeof chan) == 0);
  CHECK((chan & 0xFFu) == 0x22u); /* channel 2, TX and RX */

  dwSetReceiveWaitTimeout(&dwm, 10000);
  dwCommitConfiguration(&dwm);
  receive_mode();
  CHECK(!fake_dw1000_irq(&chip));
  CHECK(chip.stats.bad_register == 0);
  CHECK(chip.stats.out_of_range == 0);
  CHECK(chip.stats.read_only_writes == 0);
  CHECK(chip.stats.short_header == 0);
  CHECK(chip.stats.no_cs == 0);
}

/* The interrupt path of locodeck.c's uwbTask: dwHandleInterrupt while the IRQ pin is high. */
static void service_irq(void)
{
  for (int guard = 0; fake_dw1000_irq(&chip) && guard < 4; guard++) {
    dwHandleInterrupt(&dwm);
  }
  CHECK(!fake_dw1000_irq(&chip));
}

static void fill_frame(uint8_t *f, size_t n, uint32_t seed)
{
  for (size_t i = 0; i < n; i++) {
    seed = seed * 1103515245u + 12345u;
    f[i] = (uint8_t)(seed >> 16);
  }
}

static void test_receive(void)
{
  start_like_locodeck();
  static const uint64_t stamps[] = {
    0x0000000000ull, 0x0000000001ull, 0x00000001FFull, 0x00FFFFFFFFull, 0x0100000000ull,
    0x7FFFFFFFFFull, 0x8000000000ull, 0xFFFFFFFFFEull, 0xFFFFFFFFFFull, 0x123456789Aull,
  };
  /* from 1: libdw1000's dwGetDataLength reports an empty frame as 2 bytes (its FCS) */
  static const size_t lens[] = {1, 2, 3, 21, 60, 124, FAKE_DW1000_FRAME_MAX};
  uint8_t frame[FAKE_DW1000_FRAME_MAX];
  unsigned n = 0;
  for (size_t s = 0; s < sizeof stamps / sizeof stamps[0]; s++) {
    for (size_t l = 0; l < sizeof lens / sizeof lens[0]; l++) {
      fill_frame(frame, lens[l], (uint32_t)(s * 31 + l));
      fake_dw1000_set_time(&chip, stamps[s] + 1000);
      CHECK(fake_dw1000_inject_rx(&chip, frame, lens[l], stamps[s]));
      CHECK(fake_dw1000_irq(&chip));
      /* the receiver is off and the frame pending until the driver has handled it */
      CHECK(!fake_dw1000_inject_rx(&chip, frame, lens[l], stamps[s]));
      unsigned before = rx_calls;
      service_irq();
      n++;
      CHECK(rx_calls == before + 1);
      CHECK(rx_len == lens[l]);
      CHECK(memcmp(rx_data, frame, lens[l]) == 0);
      if (rx_stamp.full != stamps[s]) {
        fprintf(stderr, "stamp 0x%010" PRIx64 " read back as 0x%010" PRIx64 "\n", stamps[s],
                (uint64_t)rx_stamp.full);
        failures++;
      }
      /* receiver off after a good frame, until the tag re-arms it */
      CHECK(!fake_dw1000_inject_rx(&chip, frame, lens[l], stamps[s]));
      receive_mode();
    }
  }
  CHECK(chip.stats.rx_frames == n);
  CHECK(chip.stats.rx_refused_off == n * 2); /* the pending check comes after the receiver's */

  /* pending: the receiver on again before the status is cleared */
  CHECK(fake_dw1000_inject_rx(&chip, frame, 10, 5));
  dwStartReceive(&dwm);
  CHECK(!fake_dw1000_inject_rx(&chip, frame, 10, 6));
  CHECK(chip.stats.rx_refused_pending == 1);
  service_irq();
  receive_mode();

  CHECK(!fake_dw1000_inject_rx(&chip, frame, FAKE_DW1000_FRAME_MAX + 1, 7));
  CHECK(chip.stats.rx_refused_size == 1);

  /* IRQ follows SYS_MASK: nothing enabled, no IRQ */
  uint32_t none = 0;
  dwSpiWrite(&dwm, SYS_MASK, NO_SUB, &none, sizeof none);
  CHECK(fake_dw1000_inject_rx(&chip, frame, 10, 8));
  CHECK(!fake_dw1000_irq(&chip));
  CHECK(dwSpiRead32(&dwm, SYS_STATUS, NO_SUB) & (1ul << RXFCG_BIT));
  CHECK(!(dwSpiRead32(&dwm, SYS_STATUS, NO_SUB) & 1ul)); /* IRQS */
  dwWriteSystemEventMaskRegister(&dwm);
  CHECK(fake_dw1000_irq(&chip));
  CHECK(dwSpiRead32(&dwm, SYS_STATUS, NO_SUB) & 1ul);
  service_irq();
  CHECK(chip.stats.bad_register == 0 && chip.stats.out_of_range == 0);
}

static void expect_tx(const uint8_t *frame, size_t len, uint64_t ticks)
{
  uint8_t out[FAKE_DW1000_FRAME_MAX];
  uint64_t t = 0;
  CHECK(fake_dw1000_take_tx(&chip, out, sizeof out, &t) == len);
  CHECK(memcmp(out, frame, len) == 0);
  if (t != ticks) {
    fprintf(stderr, "tx at 0x%010" PRIx64 ", expected 0x%010" PRIx64 "\n", t, ticks);
    failures++;
  }
  dwTime_t stamp = {.full = 0};
  dwGetTransmitTimestamp(&dwm, &stamp);
  CHECK(stamp.full == ticks);
  CHECK(fake_dw1000_take_tx(&chip, out, sizeof out, &t) == 0);
}

static void test_transmit(void)
{
  start_like_locodeck();
  uint8_t frame[FAKE_DW1000_FRAME_MAX];
  fill_frame(frame, 40, 7);

  /* immediate (lpsTdoa3Tag.c sendLppShort): at SYS_TIME */
  fake_dw1000_set_time(&chip, 0x1234567FFFull);
  dwTime_t now = {.full = 0};
  dwGetSystemTimestamp(&dwm, &now);
  CHECK(now.full == 0x1234567E00ull); /* SYS_TIME's low 9 bits read 0 */
  dwIdle(&dwm);
  dwNewTransmit(&dwm);
  dwSetDefaults(&dwm);
  dwSetData(&dwm, frame, 40);
  dwStartTransmit(&dwm);
  CHECK(fake_dw1000_irq(&chip));
  service_irq();
  CHECK(tx_calls == 1);
  expect_tx(frame, 40, now.full);

  /* delayed with dwSetTxRxTime (lpsTdoa3Tag.c setupTx: SYS_TIME + TX_DELAY_TIME) */
  dwTime_t at = {.full = (now.full + 0x0400000000ull) & FAKE_DW1000_TIME_MASK};
  fill_frame(frame, 60, 8);
  dwIdle(&dwm);
  dwSetData(&dwm, frame, 60);
  dwNewTransmit(&dwm);
  dwSetDefaults(&dwm);
  dwSetTxRxTime(&dwm, at);
  dwStartTransmit(&dwm);
  service_irq();
  CHECK(tx_calls == 2);
  expect_tx(frame, 60, at.full & ~(uint64_t)0x1FF);

  /* delayed with dwSetDelay, across the 40-bit wrap, with a non-zero antenna delay: the time
   * dwSetDelay promises is the TX_STAMP the chip reports */
  dwTime_t antd = {.full = 16384};
  dwSetAntenaDelay(&dwm, antd);
  dwCommitConfiguration(&dwm);
  fake_dw1000_set_time(&chip, 0xFFFFFF0000ull);
  fill_frame(frame, 21, 9);
  dwNewTransmit(&dwm);
  dwSetDefaults(&dwm);
  dwSetData(&dwm, frame, 21);
  dwTime_t delay = {.full = 0x20000};
  dwTime_t promised = dwSetDelay(&dwm, &delay);
  dwStartTransmit(&dwm);
  service_irq();
  expect_tx(frame, 21, promised.full & FAKE_DW1000_TIME_MASK);
  CHECK(chip.stats.tx_late == 0);

  /* a delayed time already past is counted */
  dwNewTransmit(&dwm);
  dwSetData(&dwm, frame, 21);
  dwSetTxRxTime(&dwm, (dwTime_t){.full = 0x1000});
  fake_dw1000_set_time(&chip, 0x2000);
  dwStartTransmit(&dwm);
  CHECK(chip.stats.tx_late == 1);
  service_irq();

  /* receiver on after a transmission only with WAIT4RESP (lpsTwrTag.c) */
  dwNewTransmit(&dwm);
  dwSetData(&dwm, frame, 21);
  dwStartTransmit(&dwm);
  CHECK(!chip.rx_on);
  service_irq();
  dwNewTransmit(&dwm);
  dwSetData(&dwm, frame, 21);
  dwWaitForResponse(&dwm, true);
  dwStartTransmit(&dwm);
  CHECK(chip.rx_on);
  dwWaitForResponse(&dwm, false);
  service_irq();

  /* held: a second frame replaces an untaken one; a small cap drops it */
  CHECK(chip.stats.tx_overwritten == 2);
  uint8_t small[4];
  CHECK(fake_dw1000_take_tx(&chip, small, sizeof small, NULL) == 0);
  CHECK(chip.stats.tx_cap_small == 1);
  CHECK(fake_dw1000_take_tx(&chip, small, sizeof small, NULL) == 0);
  CHECK(chip.stats.bad_register == 0 && chip.stats.out_of_range == 0);
}

/* Raw SPI: one transaction from bytes. */
static void raw(const uint8_t *tx, uint8_t *rx, size_t len)
{
  fake_dw1000_spi(&chip, tx, rx, len, true);
  fake_dw1000_cs(&chip, false);
}

static void test_malformed(void)
{
  fake_dw1000_init(&chip);
  uint8_t tx[300], rx[300];
  memset(tx, 0xA5, sizeof tx);

  /* unknown register: read 0, counted once */
  tx[0] = 0x3F;
  raw(tx, rx, 10);
  CHECK(chip.stats.bad_register == 1);
  for (int i = 1; i < 10; i++) {
    CHECK(rx[i] == 0);
  }
  tx[0] = 0x80 | 0x3B; /* write */
  raw(tx, rx, 10);
  CHECK(chip.stats.bad_register == 2);

  /* past the end of DEV_ID: the in-range bytes answer, the rest reads 0, counted once */
  tx[0] = 0x00;
  raw(tx, rx, 1 + 12);
  CHECK(rx[1] == 0x30 && rx[2] == 0x01 && rx[3] == 0xCA && rx[4] == 0xDE);
  CHECK(rx[5] == 0 && rx[12] == 0);
  CHECK(chip.stats.out_of_range == 1);

  /* a 3-byte header: sub-address 0x7FFF of PMSC */
  uint8_t far[] = {0x80 | 0x40 | 0x36, 0x80 | 0x7F, 0xFF, 1, 2, 3};
  raw(far, rx, sizeof far);
  CHECK(chip.stats.out_of_range == 2);

  /* an LDE_IF window by its 3-byte header, and the gap between windows */
  uint8_t lde_w[] = {0x80 | 0x40 | 0x2E, 0x80 | (0x2804 & 0x7F), 0x2804 >> 7, 0x11, 0x22};
  raw(lde_w, rx, sizeof lde_w);
  uint8_t lde_r[] = {0x40 | 0x2E, 0x80 | (0x2804 & 0x7F), 0x2804 >> 7, 0, 0, 0};
  raw(lde_r, rx, sizeof lde_r);
  CHECK(rx[3] == 0x11 && rx[4] == 0x22 && rx[5] == 0);
  CHECK(chip.stats.out_of_range == 3);

  /* writes to read-only registers are ignored */
  uint8_t ro[] = {0x80 | 0x00, 0, 0, 0, 0};
  raw(ro, rx, sizeof ro);
  CHECK(chip.stats.read_only_writes == 1);
  uint8_t id[] = {0x00, 0, 0, 0, 0};
  raw(id, rx, sizeof id);
  CHECK(rx[4] == 0xDE);

  /* a header cut short by the chip select */
  uint8_t cut[] = {0x40 | 0x36};
  raw(cut, rx, sizeof cut);
  CHECK(chip.stats.short_header == 1);

  /* bytes with the chip select high */
  fake_dw1000_spi(&chip, tx, rx, 4, false);
  CHECK(chip.stats.no_cs == 1);
  CHECK(rx[0] == 0xFF && rx[3] == 0xFF);

  /* NULL buffers (zeros sent: a DEV_ID read of 7 bytes, past its end), a zero-length exchange */
  fake_dw1000_spi(&chip, NULL, NULL, 8, true);
  fake_dw1000_spi(&chip, tx, rx, 0, true);
  fake_dw1000_cs(&chip, false);
  CHECK(chip.stats.out_of_range == 4);

  /* a transaction split across exchanges while the chip select stays low (EUI write, read) */
  uint8_t eui[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  uint8_t h = 0x80 | 0x01;
  fake_dw1000_cs(&chip, true);
  fake_dw1000_spi(&chip, &h, rx, 1, false);
  fake_dw1000_spi(&chip, eui, rx, 3, false);
  fake_dw1000_spi(&chip, eui + 3, rx, 5, false);
  fake_dw1000_cs(&chip, false);
  uint8_t sub[] = {0x40 | 0x01, 0x02};
  uint8_t back[6] = {0};
  fake_dw1000_spi(&chip, sub, rx, 1, true);
  fake_dw1000_spi(&chip, sub + 1, rx, 1, false);
  fake_dw1000_spi(&chip, NULL, back, sizeof back, false);
  fake_dw1000_cs(&chip, false);
  CHECK(memcmp(back, eui + 2, 6) == 0);

  /* a TX_FCTRL length the buffer cannot hold: counted, nothing captured */
  uint8_t fctrl[] = {0x80 | 0x08, 0xFF, 0x03};
  raw(fctrl, rx, sizeof fctrl);
  uint8_t start[] = {0x80 | 0x0D, 0x02};
  raw(start, rx, sizeof start);
  CHECK(chip.stats.tx_bad_length == 1);
  CHECK(fake_dw1000_take_tx(&chip, rx, sizeof rx, NULL) == 0);

  /* a long write runs past TX_BUFFER: the 127 bytes land, the rest is counted */
  tx[0] = 0x80 | 0x09;
  raw(tx, rx, 1 + 200);
  CHECK(chip.stats.out_of_range == 5);
  CHECK(chip.regs[0] == 0x30); /* DEV_ID untouched */

  /* the soft reset: CHAN_CTRL back to its reset value, status cleared, receiver off */
  uint8_t chan[] = {0x80 | 0x1F, 0x22, 0, 0, 0};
  raw(chan, rx, sizeof chan);
  uint8_t rxon[] = {0x80 | 0x40 | 0x0D, 0x01, 0x01};
  raw(rxon, rx, sizeof rxon);
  CHECK(chip.rx_on);
  uint8_t rst[] = {0x80 | 0x40 | 0x36, 0x03, 0x00};
  raw(rst, rx, sizeof rst);
  CHECK(chip.stats.soft_resets == 1);
  CHECK(!chip.rx_on);
  uint8_t chan_r[] = {0x1F, 0, 0, 0, 0};
  raw(chan_r, rx, sizeof chan_r);
  CHECK(rx[1] == 0x55);
}

int main(void)
{
  test_receive();
  test_transmit();
  test_malformed();
  if (failures) {
    fprintf(stderr, "test_fake_dw1000: %d failure(s)\n", failures);
    return 1;
  }
  printf("test_fake_dw1000: ok (libdw1000 start-up, %u receptions, %u transmissions, raw SPI)\n",
         rx_calls, tx_calls);
  return 0;
}
