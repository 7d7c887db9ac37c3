/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * A DW1000 register model that answers Bitcraze's libdw1000 over SPI as the chip would, so the
 * Loco deck driver (locodeck.c), its algorithms and the TDoA engine handle every injected frame
 * as a reception (locodeck.c: EXTI -> uwbTask -> dwHandleInterrupt -> the algorithm's rx
 * callback). Portable C: no OS, no allocation, no globals; all state in fake_dw1000_t, which the
 * caller allocates; time is passed in.
 *
 * SPI (the DW1000 user manual's transaction formats): a transaction is everything sent while the chip select is low:
 * a header of 1-3 bytes, then data. Header byte 0: bit 7 write, bit 6 a sub-address follows,
 * bits 5-0 the register id. Byte 1 (if bit 6): bit 7 a third byte follows, bits 6-0 the low 7
 * bits of the sub-address; byte 2: its bits 14-7. Data bytes then read or write the register
 * from the sub-address on, one byte each. A transaction may span several fake_dw1000_spi calls.
 *
 * Modelled (what libdw1000 and the Loco algorithms use; docs/crazyflie.md §4.2 and §4.3):
 *   DEV_ID     0xDECA0130, read-only
 *   SYS_STATUS write 1 to clear; a reception sets RXPRD, SFDD, LDEDONE, PHD, RXDFR, RXFCG; a
 *              transmission sets TXFRB, TXPRS, TXPHS, TXFRS; bit 0 (IRQS) reads the IRQ state
 *   SYS_CTRL   TRXOFF: receiver off; TXSTRT: transmit now, or at DX_TIME with TXDLYS (receiver
 *              on afterwards with WAIT4RESP, off otherwise); RXENAB: receiver on (RXDLYS is taken
 *              as "now"). These bits read back as 0 (self-clearing); the others as written.
 *   RX_FINFO   RXFLEN/RXFLE = frame bytes + 2 (FCS), RXPACC = FAKE_DW1000_RXPACC
 *   RX_BUFFER  the frame, then its IEEE 802.15.4 FCS
 *   RX_TIME    RX_STAMP and RX_RAWST = the injected 40-bit stamp
 *   RX_FQUAL   all 0: CIR_PWR = 0, so dwCorrectTimestamp returns without a range-bias
 *              correction and the injected stamp reaches the TDoA engine bit-exact
 *              (docs/crazyflie.md §4.2)
 *   TX_TIME    TX_STAMP = (DX_TIME with its low 9 bits cleared, or SYS_TIME for an immediate
 *              transmission) + TX_ANTD, modulo 2^40 (locodeck sets TX_ANTD to 0)
 *   SYS_TIME   the time of the last fake_dw1000_set_time, low 9 bits 0 as on the chip
 *   PMSC_CTRL0 writing SOFTRESET (bits 31-28) as 0 resets the chip: receiver off, status clear,
 *              every register back to its reset value (a pending transmission is kept)
 *   every other register libdw1000 touches: plain bytes that read back what was written
 *              (CHAN_CTRL, SYS_MASK, TX_FCTRL, TX_BUFFER, DX_TIME, ...); chip reset values for
 *              PANADR, SYS_CFG, TX_FCTRL, CHAN_CTRL and PMSC_CTRL0, 0 elsewhere
 * Not modelled: receive timeouts and errors, double buffering, frames longer than 127 bytes
 * (extended frame length), delayed reception, the IRQ polarity bit (the pin is active high,
 * as libdw1000 configures it), MISO during header bytes and writes (reads as 0).
 *
 * Every access to an unknown register or beyond a modelled register is ignored (reads give 0)
 * and counted once per transaction; nothing the SPI side sends can make it misbehave.
 */
#ifndef FAKE_DW1000_H
#define FAKE_DW1000_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define FAKE_DW1000_DEV_ID 0xDECA0130u /* dwConfigure checks it (docs/crazyflie.md §4.2) */
/* Largest frame without its FCS: a standard 802.15.4 PHY frame is at most 127 bytes. */
#define FAKE_DW1000_FRAME_MAX 125u
#define FAKE_DW1000_BUFFER_LEN 127u
#define FAKE_DW1000_RXPACC 120u /* preamble symbols accumulated, as for a 128-symbol preamble */
#define FAKE_DW1000_TIME_MASK 0xFFFFFFFFFFull /* 40-bit DW1000 time, 63.8976 GHz ticks */
#define FAKE_DW1000_REGS_LEN 571u

/* Events, each counted from fake_dw1000_init on (wrap at 2^32). */
typedef struct fake_dw1000_stats {
  uint32_t transactions;       /* SPI transactions with a complete header */
  uint32_t bad_register;       /* transactions naming a register that is not modelled */
  uint32_t out_of_range;       /* transactions reaching past the end of a modelled register */
  uint32_t read_only_writes;   /* transactions writing a read-only register (ignored) */
  uint32_t no_cs;              /* fake_dw1000_spi calls outside a transaction (ignored) */
  uint32_t short_header;       /* transactions that ended inside their header */
  uint32_t soft_resets;        /* SOFTRESET cycles */
  uint32_t rx_frames;          /* frames received (fake_dw1000_inject_rx returned true) */
  uint32_t rx_refused_off;     /* injected while the receiver was off */
  uint32_t rx_refused_pending; /* injected while the previous frame's RXDFR/RXFCG was set */
  uint32_t rx_refused_size;    /* injected longer than FAKE_DW1000_FRAME_MAX */
  uint32_t tx_frames;          /* TXSTRT commands */
  uint32_t tx_bad_length;      /* TXSTRT with TX_FCTRL's length < 2 or > 127: nothing captured */
  uint32_t tx_overwritten;     /* captured frames replaced before fake_dw1000_take_tx took them */
  uint32_t tx_late;            /* delayed transmissions whose DX_TIME was not after SYS_TIME */
  uint32_t tx_cap_small;       /* frames dropped by fake_dw1000_take_tx for a too small cap */
} fake_dw1000_stats_t;

typedef struct fake_dw1000 {
  /* Register bytes, little-endian as on the chip (layout: the table in fake_dw1000.c). */
  uint8_t regs[FAKE_DW1000_REGS_LEN];
  /* The frame of the last transmission, until fake_dw1000_take_tx takes it. */
  uint8_t tx_frame[FAKE_DW1000_FRAME_MAX];
  uint8_t tx_len;
  bool tx_pending;
  uint64_t tx_ticks;
  uint64_t sys_ticks; /* 40-bit */
  bool rx_on;
  /* The transaction in progress. */
  bool cs_low;
  bool in_txn;
  uint8_t hdr[3];
  uint8_t hdr_len;
  uint8_t hdr_need;
  uint8_t txn_flags; /* which errors this transaction has counted already */
  uint8_t reg;       /* index of the register window of the last data byte */
  uint32_t addr;     /* sub-address of the next data byte */
  fake_dw1000_stats_t stats;
} fake_dw1000_t;

/* Power-on state: receiver off, no status, registers at their reset values, SYS_TIME 0. */
void fake_dw1000_init(fake_dw1000_t *d);

/* One SPI exchange of len bytes to the chip (tx; NULL sends zeros) and from it (rx; NULL
 * discards). cs_asserted_at_start: true when the chip select went low just before this exchange,
 * so its first byte is a header's (a new transaction begins; any unfinished one ends); false
 * when it continues the transaction of the previous exchange while the chip select stayed low.
 * An exchange with false while no transaction is open (after fake_dw1000_cs(d, false), or
 * before any) is ignored, rx filled with 0xFF (MISO undriven), and counted in stats.no_cs.
 * Locodeck's spiRead/spiWrite make one spiExchange per transaction: pass true every time. */
void fake_dw1000_spi(fake_dw1000_t *d, const uint8_t *tx, uint8_t *rx, size_t len,
                     bool cs_asserted_at_start);

/* The chip select: low = true opens a transaction (as cs_asserted_at_start does), false ends
 * it. Optional for callers that pass cs_asserted_at_start; repeated levels change nothing. */
void fake_dw1000_cs(fake_dw1000_t *d, bool low);

/* A frame (without FCS) arriving at rx_ticks (40-bit DW1000 time of its RMARKER, as the firmware
 * will read it from RX_TIME). Refused (false, counted) when the receiver is off, when the
 * previous frame is still pending (RXDFR or RXFCG not cleared), or when len exceeds
 * FAKE_DW1000_FRAME_MAX. On success the receiver turns off, as the chip's does after a good
 * frame; the IRQ rises if SYS_MASK enables the RX bits. */
bool fake_dw1000_inject_rx(fake_dw1000_t *d, const uint8_t *frame, size_t len, uint64_t rx_ticks);

/* SYS_TIME follows the injected timeline: the chip's 40-bit clock now reads sys_ticks. */
void fake_dw1000_set_time(fake_dw1000_t *d, uint64_t sys_ticks);

/* The IRQ pin: high while any SYS_STATUS bit enabled in SYS_MASK is set. It can change after
 * fake_dw1000_spi (a transmission sets TXFRS; a status write clears bits), fake_dw1000_inject_rx
 * and fake_dw1000_init. */
bool fake_dw1000_irq(const fake_dw1000_t *d);

/* The last transmitted frame (without FCS) into out, its TX_STAMP into *tx_ticks (may be NULL);
 * returns its length, 0 when nothing was sent since the last call. A frame longer than cap is
 * dropped (counted in stats.tx_cap_small). One frame is held: call after each fake_dw1000_spi
 * that may have started a transmission, or a second one replaces it (stats.tx_overwritten). */
size_t fake_dw1000_take_tx(fake_dw1000_t *d, uint8_t *out, size_t cap, uint64_t *tx_ticks);

#endif
