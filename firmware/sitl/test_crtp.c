/* SPDX-License-Identifier: GPL-3.0-or-later */
/* CRTP side of the SITL: registry conversions and TOC CRC, the log and param subsystems byte by
 * byte as cflib 0.1.34 expects them (docs/crtp_cflib.md §4-§7), and the port dispatcher. */
#include <math.h>
#include <string.h>

#include "logsys.h"
#include "paramsys.h"
#include "registry.h"
#include "sitl.h"
#include "link_test.h"
#include "sitl_vars.h"

typedef struct {
  crtp_packet_t pk[256];
  size_t n;
} capture_t;

static void capture(void *ctx, const crtp_packet_t *pk)
{
  capture_t *c = ctx;
  if (c->n < 256) {
    c->pk[c->n] = *pk;
  }
  c->n++;
}

static crtp_packet_t make(uint8_t port, uint8_t ch, const uint8_t *data, size_t n)
{
  crtp_packet_t pk;
  crtp_init(&pk, port, ch);
  memcpy(pk.data, data, n);
  pk.size = (uint8_t)n;
  return pk;
}

static bool is(const crtp_packet_t *pk, uint8_t port, uint8_t ch, const uint8_t *data, size_t n)
{
  return pk->port == port && pk->channel == ch && pk->size == n && memcmp(pk->data, data, n) == 0;
}

/* --- registry --- */

typedef struct {
  float f;
  uint8_t u8;
  int16_t i16;
  uint32_t u32;
  float rate_calls;
} vars_t;

static void get_calls(void *base, uint64_t now_us, void *out)
{
  vars_t *v = base;
  v->rate_calls += 1.0f;
  float f = (float)(now_us / 1000u);
  memcpy(out, &f, 4);
}

#define V(g, n, t, field) {{g, n, t}, offsetof(vars_t, field), sizeof(((vars_t *)0)->field), NULL}
static const sitl_log_var_t test_vars[] = {
  V("grp", "f", SITL_LOG_FLOAT, f),
  V("grp", "u8", SITL_LOG_UINT8, u8),
  V("grp", "i16", SITL_LOG_INT16, i16),
  V("other", "u32", SITL_LOG_UINT32, u32),
  {{"other", "ms", SITL_LOG_FLOAT}, 0, 0, get_calls},
};

static void test_registry(void)
{
  CHECK_EQ(sitl_float_to_half(1.0f), 0x3C00);
  CHECK_EQ(sitl_float_to_half(-2.0f), 0xC000);
  CHECK_EQ(sitl_float_to_half(65504.0f), 0x7BFF);
  CHECK_EQ(sitl_float_to_half(65520.0f), 0x7C00);   /* rounds up to infinity */
  CHECK_EQ(sitl_float_to_half(1e-8f), 0);
  CHECK_EQ(sitl_float_to_half(5.9604645e-8f), 1);   /* smallest subnormal */
  CHECK_EQ(sitl_float_to_half(0.333333343f), 0x3555);
  CHECK_EQ(sitl_float_to_half(INFINITY), 0x7C00);
  CHECK((sitl_float_to_half(NAN) & 0x7C00) == 0x7C00 && (sitl_float_to_half(NAN) & 0x3FF) != 0);

  uint8_t out[4];
  sitl_value_t f = {true, -3.75f, 0};
  sitl_log_value_encode(f, SITL_LOG_INT8, out);
  CHECK_EQ((int8_t)out[0], -3);                     /* truncation toward zero */
  sitl_log_value_encode(f, SITL_LOG_UINT16, out);
  CHECK(out[0] == 0xFD && out[1] == 0xFF);          /* low bytes of the int, as log.c */
  f.f = 1e12f;
  sitl_log_value_encode(f, SITL_LOG_INT32, out);
  CHECK(out[0] == 0xFF && out[1] == 0xFF && out[2] == 0xFF && out[3] == 0x7F); /* saturated */
  sitl_value_t i = {false, 0.0f, 300};
  sitl_log_value_encode(i, SITL_LOG_UINT8, out);
  CHECK_EQ(out[0], 44);
  sitl_log_value_encode(i, SITL_LOG_FLOAT, out);
  float back;
  memcpy(&back, out, 4);
  CHECK(back == 300.0f);

  sitl_toc_entry_t a = {"group", "name", 7}, b = {"group", "name", 6}, c = {"group", "nam", 7};
  uint32_t ca = sitl_toc_crc_add(0, &a);
  CHECK(ca != sitl_toc_crc_add(0, &b));
  CHECK(ca != sitl_toc_crc_add(0, &c));
  CHECK(sitl_toc_crc_add(sitl_toc_crc_add(0, &a), &b) != sitl_toc_crc_add(sitl_toc_crc_add(0, &b), &a));
  sitl_toc_entry_t too_long = {"abcdefghijkl", "mnopqrstuvwx", 7}; /* 12 + 12 + 2 = 26: fits */
  CHECK_EQ(sitl_toc_entry_check(&too_long), 0);
  too_long.name = "mnopqrstuvwxy";
  CHECK_EQ(sitl_toc_entry_check(&too_long), -1);
  sitl_toc_entry_t empty = {"g", "", 7};
  CHECK_EQ(sitl_toc_entry_check(&empty), -1);
}

/* --- log --- */

static void test_log_toc(void)
{
  vars_t v = {0};
  sitl_log_t l;
  capture_t c = {0};
  crtp_sink_t out = {capture, &c};
  CHECK_EQ(sitl_log_init(&l, test_vars, 5, &v), 0);

  uint8_t info[] = {0x03};
  crtp_packet_t rx = make(CRTP_PORT_LOG, 0, info, 1);
  sitl_log_handle(&l, &rx, 0, &out);
  uint8_t want_info[9] = {0x03, 5, 0};
  memcpy(&want_info[3], &l.crc, 4);
  want_info[7] = 16;
  want_info[8] = 128;
  CHECK(is(&c.pk[0], CRTP_PORT_LOG, 0, want_info, 9));

  uint8_t item[] = {0x02, 2, 0};
  rx = make(CRTP_PORT_LOG, 0, item, 3);
  sitl_log_handle(&l, &rx, 0, &out);
  const uint8_t want_item[] = {0x02, 2, 0, SITL_LOG_INT16, 'g', 'r', 'p', 0, 'i', '1', '6', 0};
  CHECK(is(&c.pk[1], CRTP_PORT_LOG, 0, want_item, sizeof(want_item))); /* exact length */

  uint8_t out_of_range[] = {0x02, 5, 0};
  rx = make(CRTP_PORT_LOG, 0, out_of_range, 3);
  sitl_log_handle(&l, &rx, 0, &out);
  const uint8_t want_oor[] = {0x02};
  CHECK(is(&c.pk[2], CRTP_PORT_LOG, 0, want_oor, 1));

  /* the CRC is over the entries: another table has another CRC */
  sitl_log_t l2;
  CHECK_EQ(sitl_log_init(&l2, test_vars, 4, &v), 0);
  CHECK(l.crc != l2.crc);
  sitl_log_var_t bad[] = {V("grp", "f", SITL_LOG_UINT8, f)}; /* size mismatch */
  CHECK(sitl_log_init(&l2, bad, 1, &v) == -1);
}

static uint8_t control(sitl_log_t *l, const uint8_t *data, size_t n, uint64_t now, capture_t *c)
{
  crtp_sink_t out = {capture, c};
  crtp_packet_t rx = make(CRTP_PORT_LOG, 1, data, n);
  size_t before = c->n;
  sitl_log_handle(l, &rx, now, &out);
  CHECK(c->n >= before + 1);
  const crtp_packet_t *r = &c->pk[before];
  CHECK(r->port == CRTP_PORT_LOG && r->channel == 1 && r->size == 3);  /* every reply: 3 bytes */
  CHECK(r->data[0] == data[0]);
  return r->data[2];
}

static void test_log_blocks(void)
{
  vars_t v = {1.5f, 200, -2, 70000, 0};
  sitl_log_t l;
  capture_t c = {0};
  crtp_sink_t out = {capture, &c};
  CHECK_EQ(sitl_log_init(&l, test_vars, 5, &v), 0);

  const uint8_t reset[] = {0x05};
  CHECK_EQ(control(&l, reset, 1, 0, &c), 0);
  /* create block 1: f as float, u8 as u8, i16 as float, u32 as FP16, plus a dangling byte */
  const uint8_t create[] = {0x06, 1, 0x77, 0, 0, 0x11, 1, 0, 0x57, 2, 0, 0x38, 3, 0, 0x07};
  CHECK_EQ(control(&l, create, sizeof(create), 0, &c), 0);
  CHECK_EQ(l.blocks[0].nops, 4);  /* n = (len - 2) / 3: the dangling type byte is not an entry */
  CHECK_EQ(control(&l, create, sizeof(create), 0, &c), SITL_EEXIST);
  const uint8_t append_missing[] = {0x07, 9, 0x07, 0, 0};
  CHECK_EQ(control(&l, append_missing, sizeof(append_missing), 0, &c), SITL_ENOENT);
  const uint8_t append_unknown_var[] = {0x07, 1, 0x07, 9, 0};
  CHECK_EQ(control(&l, append_unknown_var, sizeof(append_unknown_var), 0, &c), SITL_ENOENT);
  const uint8_t append_memory[] = {0x07, 1, 0x07, 0xFF, 0xFF};
  CHECK_EQ(control(&l, append_memory, sizeof(append_memory), 0, &c), SITL_ENOENT);
  /* 4 + 1 + 4 + 2 = 11 bytes used; 4 more floats make 27 > 26 */
  const uint8_t append_big[] = {0x07, 1, 0x07, 0, 0, 0x07, 0, 0, 0x07, 0, 0, 0x07, 0, 0};
  CHECK_EQ(control(&l, append_big, sizeof(append_big), 0, &c), SITL_E2BIG);
  CHECK_EQ(l.blocks[0].len, 23);  /* the three that fitted stay, as in log.c */

  /* start with period 10 ms (1 unit) at t = 5.5 ms; run to 1005.5 ms: exactly 100 samples */
  const uint8_t start[] = {0x03, 1, 1};
  CHECK_EQ(control(&l, start, sizeof(start), 5500, &c), 0);
  c.n = 0;
  uint64_t t;
  while (sitl_log_next_due(&l, &t) && t <= 1005500u) {
    sitl_log_run_due(&l, t, &out);
  }
  CHECK_EQ(c.n, 100);
  CHECK_EQ(l.samples, 100);
  const crtp_packet_t *first = &c.pk[0];
  CHECK(first->port == CRTP_PORT_LOG && first->channel == 2 && first->size == 4 + 23);
  CHECK_EQ(first->data[0], 1);
  CHECK_EQ(first->data[1] | (first->data[2] << 8) | (first->data[3] << 16), 15);   /* 15.5 ms */
  const crtp_packet_t *last = &c.pk[99];
  CHECK_EQ(last->data[1] | (last->data[2] << 8) | (last->data[3] << 16), 1005);
  float f;
  memcpy(&f, &first->data[4], 4);
  CHECK(f == 1.5f);
  CHECK_EQ(first->data[8], 200);
  memcpy(&f, &first->data[9], 4);
  CHECK(f == -2.0f);
  CHECK(first->data[13] == 0x00 && first->data[14] == 0x7C); /* 70000 as FP16 = +inf */

  /* stop, restart with START_V2 (ms), single shot, delete, reset */
  const uint8_t stop[] = {0x04, 1};
  CHECK_EQ(control(&l, stop, sizeof(stop), 2000000, &c), 0);
  CHECK(!sitl_log_next_due(&l, &t));
  const uint8_t start_v2[] = {0x08, 1, 25, 0};
  CHECK_EQ(control(&l, start_v2, sizeof(start_v2), 2000000, &c), 0);
  CHECK(sitl_log_next_due(&l, &t) && t == 2025000u);
  c.n = 0;
  const uint8_t once[] = {0x03, 1, 0};
  CHECK_EQ(control(&l, once, sizeof(once), 3000000, &c), 0);
  CHECK_EQ(c.n, 2);  /* reply, then one sample now */
  CHECK(c.pk[1].channel == 2 && c.pk[1].data[1] == (3000 & 0xFF));
  const uint8_t start_none[] = {0x03, 7, 1};
  CHECK_EQ(control(&l, start_none, sizeof(start_none), 0, &c), SITL_ENOENT);
  const uint8_t del[] = {0x02, 1};
  CHECK_EQ(control(&l, del, sizeof(del), 0, &c), 0);
  CHECK_EQ(control(&l, del, sizeof(del), 0, &c), SITL_ENOENT);
  CHECK_EQ(l.ops_used, 0);
  const uint8_t unknown[] = {0x42, 3};
  CHECK_EQ(control(&l, unknown, sizeof(unknown), 0, &c), SITL_ENOEXEC);
  const uint8_t short_create[] = {0x06};
  CHECK_EQ(control(&l, short_create, sizeof(short_create), 0, &c), SITL_EINVAL);

  /* 16 blocks, then ENOMEM; 128 ops in all, then ENOMEM */
  CHECK_EQ(control(&l, reset, 1, 0, &c), 0);
  uint8_t mk[2 + 3 * 9] = {0x06};
  for (unsigned k = 0; k < 9; k++) {
    mk[2 + 3 * k] = SITL_LOG_UINT8;
    mk[3 + 3 * k] = 1;
  }
  for (unsigned b = 0; b < 16; b++) {
    mk[1] = (uint8_t)(b + 1);
    CHECK_EQ(control(&l, mk, b < 14 ? sizeof(mk) : 2, 0, &c), 0);
  }
  CHECK_EQ(l.ops_used, 126);
  mk[1] = 17;
  CHECK_EQ(control(&l, mk, 2, 0, &c), SITL_ENOMEM);
  const uint8_t three[] = {0x07, 15, 1, 1, 0, 1, 1, 0, 1, 1, 0};
  CHECK_EQ(control(&l, three, sizeof(three), 0, &c), SITL_ENOMEM);
  CHECK_EQ(l.ops_used, 128);
  CHECK_EQ(control(&l, reset, 1, 0, &c), 0);
  CHECK_EQ(l.ops_used, 0);

  /* real-time catch-up: a block 5 s behind drops whole periods and stays on its grid */
  const uint8_t mk1[] = {0x06, 1, SITL_LOG_UINT8, 1, 0};
  CHECK_EQ(control(&l, mk1, sizeof(mk1), 0, &c), 0);
  CHECK_EQ(control(&l, start, sizeof(start), 0, &c), 0);
  sitl_log_resync(&l, 5000000, 1000000);
  CHECK(sitl_log_next_due(&l, &t) && t == 4000000u);
  CHECK_EQ(l.skipped, 399);
}

/* --- param --- */

typedef struct {
  uint8_t mode;
  uint16_t rate;
  float gain;
  uint8_t ro;
  int changed;
} pvars_t;

static bool at_most_1(const void *v)
{
  return *(const uint8_t *)v <= 1;
}

#define P(g, n, t, field, chk) {{g, n, t}, offsetof(pvars_t, field), sizeof(((pvars_t *)0)->field), chk}
static const sitl_param_var_t test_params[] = {
  P("fc", "mode", SITL_PARAM_UINT8, mode, at_most_1),
  P("fc", "rate", SITL_PARAM_UINT16, rate, NULL),
  P("ctl", "gain", SITL_PARAM_FLOAT, gain, NULL),
  P("ctl", "ro", SITL_PARAM_UINT8 | SITL_PARAM_RONLY, ro, NULL),
};

static void on_changed(void *ctx, uint16_t id)
{
  pvars_t *v = ctx;
  v->changed += 1 + id;
}

static void param_rx(sitl_param_t *p, uint8_t ch, const uint8_t *d, size_t n, capture_t *c)
{
  crtp_sink_t out = {capture, c};
  crtp_packet_t rx = make(CRTP_PORT_PARAM, ch, d, n);
  sitl_param_handle(p, &rx, &out);
}

static void test_params_(void)
{
  pvars_t v = {0, 50, 2.5f, 7, 0};
  sitl_param_t p;
  capture_t c = {0};
  CHECK_EQ(sitl_param_init(&p, test_params, 4, &v, on_changed, &v), 0);

  const uint8_t info[] = {0x03};
  param_rx(&p, 0, info, 1, &c);
  uint8_t want_info[7] = {0x03, 4, 0};
  memcpy(&want_info[3], &p.crc, 4);
  CHECK(is(&c.pk[0], CRTP_PORT_PARAM, 0, want_info, 7));
  const uint8_t item[] = {0x02, 3, 0};
  param_rx(&p, 0, item, 3, &c);
  const uint8_t want_item[] = {0x02, 3, 0, 0x48, 'c', 't', 'l', 0, 'r', 'o', 0};
  CHECK(is(&c.pk[1], CRTP_PORT_PARAM, 0, want_item, sizeof(want_item)));

  const uint8_t read_rate[] = {1, 0};
  param_rx(&p, 1, read_rate, 2, &c);
  const uint8_t want_read[] = {1, 0, 0, 50, 0};
  CHECK(is(&c.pk[2], CRTP_PORT_PARAM, 1, want_read, sizeof(want_read)));
  const uint8_t read_unknown[] = {9, 0};
  param_rx(&p, 1, read_unknown, 2, &c);
  const uint8_t want_enoent[] = {9, 0, SITL_ENOENT};
  CHECK(is(&c.pk[3], CRTP_PORT_PARAM, 1, want_enoent, 3));

  /* write: echoed exactly, stored, hook called */
  const uint8_t write_rate[] = {1, 0, 0x34, 0x12};
  param_rx(&p, 2, write_rate, sizeof(write_rate), &c);
  CHECK(is(&c.pk[4], CRTP_PORT_PARAM, 2, write_rate, sizeof(write_rate)));
  CHECK_EQ(v.rate, 0x1234);
  CHECK_EQ(v.changed, 2);
  /* refused by the check: echoed, value kept, VALUE_UPDATED with the value in force */
  const uint8_t write_mode[] = {0, 0, 7};
  param_rx(&p, 2, write_mode, sizeof(write_mode), &c);
  CHECK_EQ(c.n, 7);
  CHECK(is(&c.pk[5], CRTP_PORT_PARAM, 2, write_mode, sizeof(write_mode)));
  const uint8_t want_updated[] = {1, 0, 0, 0};
  CHECK(is(&c.pk[6], CRTP_PORT_PARAM, 3, want_updated, sizeof(want_updated)));
  CHECK_EQ(v.mode, 0);
  CHECK_EQ(p.refused, 1);
  /* read-only: no reply; wrong size: EINVAL; unknown: ENOENT */
  const uint8_t write_ro[] = {3, 0, 1};
  param_rx(&p, 2, write_ro, sizeof(write_ro), &c);
  CHECK_EQ(c.n, 7);
  CHECK_EQ(v.ro, 7);
  const uint8_t write_short[] = {1, 0, 5};
  param_rx(&p, 2, write_short, sizeof(write_short), &c);
  const uint8_t want_einval[] = {1, 0, SITL_EINVAL};
  CHECK(is(&c.pk[7], CRTP_PORT_PARAM, 2, want_einval, 3));

  /* misc: set by name (ok, wrong type, read-only, unknown) */
  const uint8_t by_name[] = {0, 'c', 't', 'l', 0, 'g', 'a', 'i', 'n', 0, 0x06, 0x00, 0x00, 0x80, 0x3F};
  param_rx(&p, 3, by_name, sizeof(by_name), &c);
  const uint8_t want_by_name[] = {0, 'c', 't', 'l', 0, 'g', 'a', 'i', 'n', 0, 0};
  CHECK(is(&c.pk[8], CRTP_PORT_PARAM, 3, want_by_name, sizeof(want_by_name)));
  CHECK(v.gain == 1.0f);
  uint8_t wrong_type[sizeof(by_name)];
  memcpy(wrong_type, by_name, sizeof(by_name));
  wrong_type[10] = 0x08;
  param_rx(&p, 3, wrong_type, sizeof(wrong_type), &c);
  CHECK(c.pk[9].size == 11 && c.pk[9].data[10] == SITL_EINVAL);
  const uint8_t by_name_ro[] = {0, 'c', 't', 'l', 0, 'r', 'o', 0, 0x08, 1};
  param_rx(&p, 3, by_name_ro, sizeof(by_name_ro), &c);
  CHECK(c.pk[10].size == 9 && c.pk[10].data[8] == SITL_EACCES);
  const uint8_t by_name_unknown[] = {0, 'x', 0, 'y', 0, 0x08, 1};
  param_rx(&p, 3, by_name_unknown, sizeof(by_name_unknown), &c);
  CHECK(c.pk[11].size == 6 && c.pk[11].data[5] == SITL_ENOENT);
  const uint8_t by_name_unterminated[] = {0, 'x', 0, 'y'};
  size_t before = c.n;
  param_rx(&p, 3, by_name_unterminated, sizeof(by_name_unterminated), &c);
  CHECK_EQ(c.n, before);

  /* misc: defaults v1 / v2, extended type v1 / v2, persistent */
  const uint8_t def_v2[] = {8, 1, 0};
  param_rx(&p, 3, def_v2, 3, &c);
  const uint8_t want_def_v2[] = {8, 1, 0, 0, 50, 0};
  CHECK(is(&c.pk[12], CRTP_PORT_PARAM, 3, want_def_v2, sizeof(want_def_v2)));
  const uint8_t def_v1[] = {6, 2, 0};
  param_rx(&p, 3, def_v1, 3, &c);
  const uint8_t want_def_v1[] = {6, 2, 0, 0x00, 0x00, 0x20, 0x40};
  CHECK(is(&c.pk[13], CRTP_PORT_PARAM, 3, want_def_v1, sizeof(want_def_v1)));
  const uint8_t def_unknown[] = {8, 9, 0};
  param_rx(&p, 3, def_unknown, 3, &c);
  const uint8_t want_def_unknown[] = {8, 9, 0, SITL_ENOENT};
  CHECK(is(&c.pk[14], CRTP_PORT_PARAM, 3, want_def_unknown, 4));
  const uint8_t ext_v2[] = {7, 0, 0};
  param_rx(&p, 3, ext_v2, 3, &c);
  const uint8_t want_ext[] = {7, 0, 0, SITL_ENOENT};
  CHECK(is(&c.pk[15], CRTP_PORT_PARAM, 3, want_ext, 4));
  const uint8_t store[] = {3, 0, 0};
  param_rx(&p, 3, store, 3, &c);
  const uint8_t want_store[] = {3, 0, 0, SITL_ENOENT};
  CHECK(is(&c.pk[16], CRTP_PORT_PARAM, 3, want_store, 4));
  before = c.n;
  const uint8_t value_updated[] = {1, 0, 0, 1};
  param_rx(&p, 3, value_updated, sizeof(value_updated), &c);
  CHECK_EQ(c.n, before);
}

/* --- dispatcher --- */

static void test_dispatch(void)
{
  static sitl_t s;
  capture_t c = {0};
  crtp_sink_t out = {capture, &c};
  CHECK_EQ(sitl_init(&s, 0x26, 1, out), 0);

  const uint8_t src[] = {0};
  crtp_packet_t rx = make(CRTP_PORT_LINK, 1, src, 1);
  sitl_handle(&s, &rx);
  CHECK(c.pk[0].port == CRTP_PORT_LINK && c.pk[0].channel == 1 && c.pk[0].size == 30);
  CHECK(memcmp(c.pk[0].data, "Bitcraze Crazyflie", 18) == 0 && c.pk[0].data[18] == 0 && c.pk[0].data[29] == 0);

  rx = make(CRTP_PORT_PLATFORM, 1, src, 1);
  sitl_handle(&s, &rx);
  const uint8_t want_version[] = {0, 12, 0, 0, 0};
  CHECK(is(&c.pk[1], CRTP_PORT_PLATFORM, 1, want_version, 5));
  const uint8_t fw[] = {1};
  rx = make(CRTP_PORT_PLATFORM, 1, fw, 1);
  sitl_handle(&s, &rx);
  CHECK(c.pk[2].size == 1 + sizeof(SITL_FIRMWARE_TAG) && memcmp(&c.pk[2].data[1], SITL_FIRMWARE_TAG, 9) == 0);

  uint8_t ping[9] = {0};
  ping[1] = 0x42;
  rx = make(CRTP_PORT_LINK, 0, ping, 9);
  sitl_handle(&s, &rx);
  CHECK(is(&c.pk[3], CRTP_PORT_LINK, 0, ping, 9));

  const uint8_t nbr[] = {1};
  rx = make(CRTP_PORT_MEM, 0, nbr, 1);
  sitl_handle(&s, &rx);
  const uint8_t want_nbr[] = {1, 1}; /* the trajectory memory (memsys.h) */
  CHECK(is(&c.pk[4], CRTP_PORT_MEM, 0, want_nbr, 2));

  const uint8_t bitfield[] = {0x0C};
  rx = make(CRTP_PORT_SUPERVISOR, 0, bitfield, 1);
  sitl_handle(&s, &rx);
  const uint8_t want_bits[] = {0x8C, 0x01, 0x00};
  CHECK(is(&c.pk[5], CRTP_PORT_SUPERVISOR, 0, want_bits, 3));
  const uint8_t arm[] = {0x01, 1};
  rx = make(CRTP_PORT_SUPERVISOR, 1, arm, 2);
  sitl_handle(&s, &rx);
  const uint8_t want_arm[] = {0x81, 1, 1};
  CHECK(is(&c.pk[6], CRTP_PORT_SUPERVISOR, 1, want_arm, 3));
  rx = make(CRTP_PORT_SUPERVISOR, 0, bitfield, 1);
  sitl_handle(&s, &rx);
  const uint8_t want_bits_armed[] = {0x8C, 0x0B, 0x00};
  CHECK(is(&c.pk[7], CRTP_PORT_SUPERVISOR, 0, want_bits_armed, 3));

  /* setpoints (legacy on close_link, generic stop) drive the standalone body (no bench), a
   * localization packet it does not know is refused; none is answered */
  const uint8_t zeros[14] = {0};
  size_t before = c.n;
  rx = make(CRTP_PORT_SETPOINT, 0, zeros, 14);
  sitl_handle(&s, &rx);
  rx = make(CRTP_PORT_SETPOINT_GENERIC, 0, zeros, 14);
  sitl_handle(&s, &rx);
  rx = make(CRTP_PORT_LOCALIZATION, 1, zeros, 3);
  sitl_handle(&s, &rx);
  CHECK_EQ(c.n, before);
  CHECK_EQ(s.n.crtp_ignored, 0);
  CHECK(s.body.active);
  CHECK_EQ(s.body.commands, 2);
  CHECK_EQ(s.body.refused, 1);

  /* the real tables are valid and their names fit */
  CHECK(sitl_log_var_count > 50 && sitl_param_var_count >= 17);
  for (uint16_t i = 0; i < sitl_log_var_count; i++) {
    CHECK_EQ(sitl_toc_entry_check(&sitl_log_vars[i].toc), 0);
  }
}

int main(void)
{
  test_registry();
  test_log_toc();
  test_log_blocks();
  test_params_();
  test_dispatch();
  return LINK_TEST_EXIT("test_crtp");
}
