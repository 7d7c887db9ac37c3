/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The DW1000 register model (fake_dw1000.h). Register ids, sub-addresses and bits are those of
 * the DW1000 user manual, as Bitcraze's libdw1000 (vendor/libdw1000/inc/dw1000.h) names them. */
#include "fake_dw1000.h"

#include <string.h>

/* Register windows: id, first sub-address, length. Each register is sized to the bytes libdw1000
 * touches (the chip's TX_BUFFER and RX_BUFFER are 1024 bytes; standard frames need 127), LDE_IF
 * as three windows into its 10 KB address space. O_<name> is the window's offset in regs[]. */
#define FAKE_REGS(X)                  \
  X(DEV_ID, 0x00, 0x0000, 4, RO)      \
  X(EUI, 0x01, 0x0000, 8, RW)         \
  X(PANADR, 0x03, 0x0000, 4, RW)      \
  X(SYS_CFG, 0x04, 0x0000, 4, RW)     \
  X(SYS_TIME, 0x06, 0x0000, 5, RO)    \
  X(TX_FCTRL, 0x08, 0x0000, 5, RW)    \
  X(TX_BUFFER, 0x09, 0x0000, 127, RW) \
  X(DX_TIME, 0x0A, 0x0000, 5, RW)     \
  X(RX_FWTO, 0x0C, 0x0000, 2, RW)     \
  X(SYS_CTRL, 0x0D, 0x0000, 4, RW)    \
  X(SYS_MASK, 0x0E, 0x0000, 4, RW)    \
  X(SYS_STATUS, 0x0F, 0x0000, 5, RW)  \
  X(RX_FINFO, 0x10, 0x0000, 4, RO)    \
  X(RX_BUFFER, 0x11, 0x0000, 127, RO) \
  X(RX_FQUAL, 0x12, 0x0000, 8, RO)    \
  X(RX_TIME, 0x15, 0x0000, 14, RO)    \
  X(TX_TIME, 0x17, 0x0000, 10, RO)    \
  X(TX_ANTD, 0x18, 0x0000, 2, RW)     \
  X(TX_POWER, 0x1E, 0x0000, 4, RW)    \
  X(CHAN_CTRL, 0x1F, 0x0000, 4, RW)   \
  X(USR_SFD, 0x21, 0x0000, 41, RW)    \
  X(AGC_CTRL, 0x23, 0x0000, 20, RW)   \
  X(GPIO_CTRL, 0x26, 0x0000, 12, RW)  \
  X(DRX_CONF, 0x27, 0x0000, 40, RW)   \
  X(RF_CONF, 0x28, 0x0000, 16, RW)    \
  X(TX_CAL, 0x2A, 0x0000, 12, RW)     \
  X(FS_CTRL, 0x2B, 0x0000, 15, RW)    \
  X(OTP_IF, 0x2D, 0x0000, 14, RW)     \
  X(LDE_CFG1, 0x2E, 0x0806, 1, RW)    \
  X(LDE_RXANTD, 0x2E, 0x1804, 4, RW)  \
  X(LDE_REPC, 0x2E, 0x2804, 2, RW)    \
  X(PMSC, 0x36, 0x0000, 44, RW)

#define X_OFFSET(name, id, sub, len, mode) O_##name, O_##name##_LAST = O_##name + (len) - 1,
enum { FAKE_REGS(X_OFFSET) O_TOTAL };
#undef X_OFFSET
_Static_assert(O_TOTAL == FAKE_DW1000_REGS_LEN, "FAKE_DW1000_REGS_LEN must match the table");

#define X_INDEX(name, id, sub, len, mode) R_##name,
enum { FAKE_REGS(X_INDEX) R_COUNT, R_NONE = 0xFF };
#undef X_INDEX
_Static_assert(R_COUNT < R_NONE, "register indices fit in a byte");
/* About 1.5 KB of register state is enough (docs/crazyflie.md §4.4). */
_Static_assert(sizeof(fake_dw1000_t) <= 1536, "the state stays within 1.5 KB");

typedef struct {
  uint8_t id;
  bool read_only;
  uint16_t sub, len, off;
} reg_window_t;

#define X_WINDOW(name, id, sub, len, mode) {(id), MODE_##mode, (sub), (len), O_##name},
#define MODE_RO true
#define MODE_RW false
static const reg_window_t k_windows[R_COUNT] = {FAKE_REGS(X_WINDOW)};
#undef X_WINDOW

/* SYS_CTRL byte 0 and 1 bits. */
#define CTRL0_TXSTRT 0x02u
#define CTRL0_TXDLYS 0x04u
#define CTRL0_TRXOFF 0x40u
#define CTRL0_WAIT4RESP 0x80u
#define CTRL1_RXENAB 0x01u
/* SYS_STATUS bits. */
#define ST_IRQS (1ul << 0)
#define ST_TX_DONE ((1ul << 4) | (1ul << 5) | (1ul << 6) | (1ul << 7)) /* TXFRB TXPRS TXPHS TXFRS */
#define ST_RX_GOOD ((1ul << 8) | (1ul << 9) | (1ul << 10) | (1ul << 11) | (1ul << 13) | (1ul << 14))
#define ST_RX_PENDING ((1ul << 13) | (1ul << 14)) /* RXDFR RXFCG */
/* PMSC_CTRL0 byte 3: SOFTRESET. */
#define PMSC3_SOFTRESET 0xF0u
/* TX_STAMP and DX_TIME: the chip ignores the low 9 bits of a delayed time; SYS_TIME has them 0. */
#define TIME_COARSE_MASK (FAKE_DW1000_TIME_MASK & ~(uint64_t)0x1FF)

/* txn_flags: each error is counted once per transaction. */
#define F_BAD_REG 0x01u
#define F_RANGE 0x02u
#define F_RO 0x04u

static void put_le(uint8_t *p, uint64_t v, size_t n)
{
  for (size_t i = 0; i < n; i++) {
    p[i] = (uint8_t)(v >> (8u * i));
  }
}

static uint64_t get_le(const uint8_t *p, size_t n)
{
  uint64_t v = 0;
  for (size_t i = n; i > 0; i--) {
    v = (v << 8) | p[i - 1];
  }
  return v;
}

static uint32_t status32(const fake_dw1000_t *d)
{
  return (uint32_t)get_le(&d->regs[O_SYS_STATUS], 4);
}

static bool irq_asserted(const fake_dw1000_t *d)
{
  uint32_t mask = (uint32_t)get_le(&d->regs[O_SYS_MASK], 4);
  return (status32(d) & mask & ~(uint32_t)ST_IRQS) != 0;
}

/* Keeps SYS_STATUS.IRQS equal to the IRQ state. */
static void update_irqs(fake_dw1000_t *d)
{
  if (irq_asserted(d)) {
    d->regs[O_SYS_STATUS] |= (uint8_t)ST_IRQS;
  } else {
    d->regs[O_SYS_STATUS] &= (uint8_t)~ST_IRQS;
  }
}

static void set_status(fake_dw1000_t *d, uint32_t bits)
{
  put_le(&d->regs[O_SYS_STATUS], status32(d) | bits, 4);
  update_irqs(d);
}

static void put_sys_time(fake_dw1000_t *d)
{
  put_le(&d->regs[O_SYS_TIME], d->sys_ticks & TIME_COARSE_MASK, 5);
}

/* Every register at its reset value (DW1000 user manual, register descriptions); PMSC_CTRL0 and
 * the timeline are the caller's to keep. */
static void reset_registers(fake_dw1000_t *d)
{
  memset(d->regs, 0, sizeof d->regs);
  put_le(&d->regs[O_DEV_ID], FAKE_DW1000_DEV_ID, 4);
  put_le(&d->regs[O_PANADR], 0xFFFFFFFFu, 4);
  put_le(&d->regs[O_SYS_CFG], 0x00001200u, 4);
  put_le(&d->regs[O_TX_FCTRL], 0x0015400Cu, 4);
  put_le(&d->regs[O_CHAN_CTRL], 0x00000055u, 4);
  put_sys_time(d);
  d->rx_on = false;
}

void fake_dw1000_init(fake_dw1000_t *d)
{
  memset(d, 0, sizeof *d);
  reset_registers(d);
  put_le(&d->regs[O_PMSC], 0xF0300200u, 4);
  d->reg = R_NONE;
}

static void soft_reset(fake_dw1000_t *d)
{
  uint8_t pmsc[4];
  memcpy(pmsc, &d->regs[O_PMSC], sizeof pmsc);
  reset_registers(d);
  memcpy(&d->regs[O_PMSC], pmsc, sizeof pmsc);
  d->stats.soft_resets++;
}

static void transmit(fake_dw1000_t *d, uint8_t ctrl0)
{
  const uint8_t *f = &d->regs[O_TX_FCTRL];
  size_t len = (size_t)(((unsigned)f[1] << 8 | f[0]) & 0x3FFu); /* TFLEN + TFLE, with the FCS */
  uint64_t at;
  if (ctrl0 & CTRL0_TXDLYS) {
    at = get_le(&d->regs[O_DX_TIME], 5) & TIME_COARSE_MASK;
    uint64_t ahead = (at - (d->sys_ticks & FAKE_DW1000_TIME_MASK)) & FAKE_DW1000_TIME_MASK;
    if (ahead == 0 || ahead > (FAKE_DW1000_TIME_MASK >> 1)) {
      d->stats.tx_late++;
    }
  } else {
    at = d->sys_ticks & TIME_COARSE_MASK;
  }
  uint64_t antd = get_le(&d->regs[O_TX_ANTD], 2);
  uint64_t stamp = (at + antd) & FAKE_DW1000_TIME_MASK;
  put_le(&d->regs[O_TX_TIME], stamp, 5);    /* TX_STAMP */
  put_le(&d->regs[O_TX_TIME + 5], at, 5);   /* TX_RAWST */
  d->stats.tx_frames++;
  if (len < 3 || len > FAKE_DW1000_BUFFER_LEN) {
    d->stats.tx_bad_length++;
  } else {
    if (d->tx_pending) {
      d->stats.tx_overwritten++;
    }
    d->tx_len = (uint8_t)(len - 2);
    memcpy(d->tx_frame, &d->regs[O_TX_BUFFER], d->tx_len);
    d->tx_ticks = stamp;
    d->tx_pending = true;
  }
  d->rx_on = (ctrl0 & CTRL0_WAIT4RESP) != 0;
  set_status(d, ST_TX_DONE);
}

/* A byte written to register window r at byte i of the window. */
static void write_byte(fake_dw1000_t *d, uint8_t r, size_t i, uint8_t b)
{
  uint8_t *p = &d->regs[k_windows[r].off + i];
  switch (r) {
  case R_SYS_STATUS:
    *p &= (uint8_t)~b;
    update_irqs(d);
    break;
  case R_SYS_MASK:
    *p = b;
    update_irqs(d);
    break;
  case R_SYS_CTRL:
    if (i == 0) {
      *p = (uint8_t)(b & ~(CTRL0_TXSTRT | CTRL0_TRXOFF));
      if (b & CTRL0_TRXOFF) {
        d->rx_on = false;
      }
      if (b & CTRL0_TXSTRT) {
        transmit(d, b);
      }
    } else if (i == 1) {
      *p = (uint8_t)(b & ~CTRL1_RXENAB);
      if (b & CTRL1_RXENAB) {
        d->rx_on = true;
      }
    } else {
      *p = b;
    }
    break;
  case R_PMSC:
    *p = b;
    if (i == 3 && (b & PMSC3_SOFTRESET) == 0) {
      soft_reset(d);
    }
    break;
  default:
    *p = b;
    break;
  }
}

static uint8_t find_window(uint8_t id, uint32_t addr)
{
  for (uint8_t r = 0; r < R_COUNT; r++) {
    const reg_window_t *w = &k_windows[r];
    if (w->id == id && addr >= w->sub && addr - w->sub < w->len) {
      return r;
    }
  }
  return R_NONE;
}

static bool known_id(uint8_t id)
{
  for (uint8_t r = 0; r < R_COUNT; r++) {
    if (k_windows[r].id == id) {
      return true;
    }
  }
  return false;
}

static void count_once(fake_dw1000_t *d, uint8_t flag, uint32_t *counter)
{
  if (!(d->txn_flags & flag)) {
    d->txn_flags |= flag;
    (*counter)++;
  }
}

static void end_transaction(fake_dw1000_t *d)
{
  if (d->in_txn && d->hdr_len > 0 && d->hdr_len < d->hdr_need) {
    d->stats.short_header++;
  }
  d->in_txn = false;
}

static void begin_transaction(fake_dw1000_t *d)
{
  end_transaction(d);
  d->in_txn = true;
  d->hdr_len = 0;
  d->hdr_need = 1;
  d->txn_flags = 0;
  d->reg = R_NONE;
  d->addr = 0;
}

static void header_byte(fake_dw1000_t *d, uint8_t b)
{
  d->hdr[d->hdr_len++] = b;
  if (d->hdr_len == 1 && (b & 0x40u)) {
    d->hdr_need = 2;
  } else if (d->hdr_len == 2 && (b & 0x80u)) {
    d->hdr_need = 3;
  }
  if (d->hdr_len < d->hdr_need) {
    return;
  }
  d->stats.transactions++;
  d->addr = d->hdr_len >= 2 ? (uint32_t)(d->hdr[1] & 0x7Fu) : 0u;
  if (d->hdr_len == 3) {
    d->addr |= (uint32_t)d->hdr[2] << 7;
  }
  if (!known_id(d->hdr[0] & 0x3Fu)) {
    count_once(d, F_BAD_REG, &d->stats.bad_register);
  }
}

/* One data byte of the current transaction: the byte read back (0 for writes and misses). */
static uint8_t data_byte(fake_dw1000_t *d, uint8_t b)
{
  uint8_t id = d->hdr[0] & 0x3Fu;
  bool write = (d->hdr[0] & 0x80u) != 0;
  uint32_t addr = d->addr;
  if (d->addr < UINT32_MAX) {
    d->addr++;
  }
  if (d->txn_flags & F_BAD_REG) {
    return 0;
  }
  uint8_t r = d->reg;
  if (r == R_NONE || addr < k_windows[r].sub || addr - k_windows[r].sub >= k_windows[r].len) {
    r = find_window(id, addr);
    d->reg = r;
  }
  if (r == R_NONE) {
    count_once(d, F_RANGE, &d->stats.out_of_range);
    return 0;
  }
  size_t i = (size_t)(addr - k_windows[r].sub);
  if (!write) {
    return d->regs[k_windows[r].off + i];
  }
  if (k_windows[r].read_only) {
    count_once(d, F_RO, &d->stats.read_only_writes);
  } else {
    write_byte(d, r, i, b);
  }
  return 0;
}

void fake_dw1000_spi(fake_dw1000_t *d, const uint8_t *tx, uint8_t *rx, size_t len,
                     bool cs_asserted_at_start)
{
  if (cs_asserted_at_start) {
    d->cs_low = true;
    begin_transaction(d);
  } else if (!d->in_txn) {
    d->stats.no_cs++;
    if (rx != NULL) {
      memset(rx, 0xFF, len);
    }
    return;
  }
  for (size_t k = 0; k < len; k++) {
    uint8_t b = tx != NULL ? tx[k] : 0u;
    uint8_t out = 0;
    if (d->hdr_len < d->hdr_need) {
      header_byte(d, b);
    } else {
      out = data_byte(d, b);
    }
    if (rx != NULL) {
      rx[k] = out;
    }
  }
}

void fake_dw1000_cs(fake_dw1000_t *d, bool low)
{
  if (low == d->cs_low) {
    return;
  }
  d->cs_low = low;
  if (low) {
    begin_transaction(d);
  } else {
    end_transaction(d);
  }
}

/* IEEE 802.15.4 FCS: CRC-16, polynomial x^16 + x^12 + x^5 + 1, reflected, initial value 0. */
static uint16_t fcs16(const uint8_t *p, size_t n)
{
  uint16_t crc = 0;
  for (size_t i = 0; i < n; i++) {
    crc ^= p[i];
    for (int k = 0; k < 8; k++) {
      crc = (crc & 1u) ? (uint16_t)((crc >> 1) ^ 0x8408u) : (uint16_t)(crc >> 1);
    }
  }
  return crc;
}

bool fake_dw1000_inject_rx(fake_dw1000_t *d, const uint8_t *frame, size_t len, uint64_t rx_ticks)
{
  if (len > FAKE_DW1000_FRAME_MAX) {
    d->stats.rx_refused_size++;
    return false;
  }
  if (!d->rx_on) {
    d->stats.rx_refused_off++;
    return false;
  }
  if (status32(d) & ST_RX_PENDING) {
    d->stats.rx_refused_pending++;
    return false;
  }
  if (len > 0) {
    memcpy(&d->regs[O_RX_BUFFER], frame, len);
  }
  put_le(&d->regs[O_RX_BUFFER + len], fcs16(frame, len), 2);
  uint32_t flen = (uint32_t)len + 2u;
  put_le(&d->regs[O_RX_FINFO], (flen & 0x3FFu) | ((uint32_t)FAKE_DW1000_RXPACC << 20), 4);
  uint64_t stamp = rx_ticks & FAKE_DW1000_TIME_MASK;
  memset(&d->regs[O_RX_TIME], 0, O_RX_TIME_LAST - O_RX_TIME + 1);
  put_le(&d->regs[O_RX_TIME], stamp, 5);     /* RX_STAMP */
  put_le(&d->regs[O_RX_TIME + 9], stamp, 5); /* RX_RAWST */
  /* CIR_PWR = 0: the injected stamp reaches the TDoA engine bit-exact (docs/crazyflie.md §4.2). */
  memset(&d->regs[O_RX_FQUAL], 0, O_RX_FQUAL_LAST - O_RX_FQUAL + 1);
  d->rx_on = false;
  d->stats.rx_frames++;
  set_status(d, ST_RX_GOOD);
  return true;
}

void fake_dw1000_set_time(fake_dw1000_t *d, uint64_t sys_ticks)
{
  d->sys_ticks = sys_ticks & FAKE_DW1000_TIME_MASK;
  put_sys_time(d);
}

bool fake_dw1000_irq(const fake_dw1000_t *d)
{
  return irq_asserted(d);
}

size_t fake_dw1000_take_tx(fake_dw1000_t *d, uint8_t *out, size_t cap, uint64_t *tx_ticks)
{
  if (!d->tx_pending) {
    return 0;
  }
  d->tx_pending = false;
  if (d->tx_len > cap) {
    d->stats.tx_cap_small++;
    return 0;
  }
  memcpy(out, d->tx_frame, d->tx_len);
  if (tx_ticks != NULL) {
    *tx_ticks = d->tx_ticks;
  }
  return d->tx_len;
}
