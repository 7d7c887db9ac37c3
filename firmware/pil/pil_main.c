/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Output, one line each (the host parses the "PIL" lines; hil/pil/run.py):
 *   PIL begin icount_shift=<N> reps=<R> ticks_per_1000_insns=<168 * 2^N>
 *   PIL calibration insns=1000 ticks=<net ticks of 1000 NOPs>
 *   PIL overhead ticks=<window of an empty call>
 *   PIL case <name> insns=<max> insns_min=<min> ticks=<max net ticks> call=<what>
 *   PIL done                      (or PIL error <what>, then a failed exit)
 * Net ticks = window - overhead window. Under -icount shift=N one instruction is 2^N ns of virtual
 * time and SysTick counts the 168 MHz core clock of that time: 168 * 2^N / 1000 ticks per
 * instruction, exactly 21.504 for N = 7, so insns = round(net * 1000 / (168 * 2^N)). The
 * calibration (1000 NOPs) must agree to one tick, or the timebase is not what this assumes. */
#include "pil_main.h"

#include <stddef.h>
#include <stdint.h>

#include "pil_cases.h"
#include "systick.h"
#include "usart2.h"

#ifndef PIL_ICOUNT_SHIFT
#error "PIL_ICOUNT_SHIFT (the -icount shift QEMU runs with) must be defined"
#endif

#define PIL_REPS 8u
#define CORE_MHZ 168u
#define TICKS_PER_1000_INSNS ((uint32_t)CORE_MHZ << PIL_ICOUNT_SHIFT)

static pil_bench_t bench;

static void nothing(void *ctx) { (void)ctx; }

/* 1000 NOPs and the return, against the empty call's single return: 1000 instructions net. */
static void thousand_nops(void *ctx) {
  (void)ctx;
  __asm__ volatile(".rept 1000\n\tnop\n\t.endr");
}

static uint32_t insns_of(uint32_t net_ticks) {
  return (uint32_t)(((uint64_t)net_ticks * 1000u + TICKS_PER_1000_INSNS / 2u) / TICKS_PER_1000_INSNS);
}

static bool fail(const char *name, const char *what) {
  pil_usart2_puts("PIL error ");
  pil_usart2_puts(name);
  pil_usart2_puts(": ");
  pil_usart2_puts(what);
  pil_usart2_puts("\n");
  return false;
}

typedef struct {
  uint32_t min;
  uint32_t max;
} pil_range_t;

/* PIL_REPS windows of fn, each after prepare(); false on a counter overflow. */
static bool time_reps(pil_call_fn_t fn, void (*prepare)(pil_bench_t *b), pil_range_t *out) {
  out->min = UINT32_MAX;
  out->max = 0u;
  for (uint32_t r = 0; r < PIL_REPS; r++) {
    if (prepare != NULL) {
      prepare(&bench);
    }
    const pil_window_t w = pil_systick_time(fn, &bench);
    if (w.overflow) {
      return false;
    }
    out->min = w.ticks < out->min ? w.ticks : out->min;
    out->max = w.ticks > out->max ? w.ticks : out->max;
  }
  return true;
}

static void put_field(const char *key, uint32_t v) {
  pil_usart2_puts(key);
  pil_usart2_put_u32(v);
}

static bool run_case(const pil_case_t *c, uint32_t overhead) {
  const char *err = c->setup(&bench);
  if (err != NULL) {
    return fail(c->name, err);
  }
  pil_range_t t;
  if (!time_reps(c->run, c->prepare, &t)) {
    return fail(c->name, "SysTick wrapped: the call exceeds one 24-bit counter period");
  }
  err = c->check(&bench);
  if (err != NULL) {
    return fail(c->name, err);
  }
  if (t.min < overhead) {
    return fail(c->name, "window shorter than the empty call's");
  }
  pil_usart2_puts("PIL case ");
  pil_usart2_puts(c->name);
  put_field(" insns=", insns_of(t.max - overhead));
  put_field(" insns_min=", insns_of(t.min - overhead));
  put_field(" ticks=", t.max - overhead);
  pil_usart2_puts(" call=");
  pil_usart2_puts(c->call);
  pil_usart2_puts("\n");
  return true;
}

bool pil_main(void) {
  pil_usart2_init();
  pil_systick_init();
  put_field("PIL begin icount_shift=", PIL_ICOUNT_SHIFT);
  put_field(" reps=", PIL_REPS);
  put_field(" ticks_per_1000_insns=", TICKS_PER_1000_INSNS);
  pil_usart2_puts("\n");

  pil_range_t empty;
  pil_range_t nops;
  if (!time_reps(nothing, NULL, &empty) || !time_reps(thousand_nops, NULL, &nops)) {
    return fail("calibration", "SysTick wrapped");
  }
  if (empty.min != empty.max || nops.min != nops.max) {
    return fail("calibration", "the same instructions gave different tick counts");
  }
  const uint32_t calibration = nops.max - empty.max;
  put_field("PIL calibration insns=1000 ticks=", calibration);
  pil_usart2_puts("\n");
  put_field("PIL overhead ticks=", empty.max);
  pil_usart2_puts("\n");
  if (calibration + 1u < TICKS_PER_1000_INSNS || calibration > TICKS_PER_1000_INSNS + 1u) {
    return fail("calibration", "1000 instructions are not 168 * 2^shift ticks: not an -icount run "
                               "with the core clock at 168 MHz");
  }
  for (size_t i = 0; i < pil_case_count; i++) {
    if (!run_case(&pil_cases[i], empty.max)) {
      return false;
    }
  }
  pil_usart2_puts("PIL done\n");
  return true;
}
