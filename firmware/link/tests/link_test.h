/* SPDX-License-Identifier: GPL-3.0-or-later */
/* A tiny assertion helper for the C unit tests of firmware/link and of cf-sitl (firmware/sitl): each
 * failed check prints its location and the test program exits non-zero at the end (LINK_TEST_EXIT).
 * Header only: one test program is one translation unit, so the counters are private to it. */
#ifndef LINK_TEST_H
#define LINK_TEST_H

#include <stdio.h>

static int link_test_failures;
static int link_test_checks;

#define CHECK(cond)                                                                 \
  do {                                                                              \
    link_test_checks++;                                                             \
    if (!(cond)) {                                                                  \
      link_test_failures++;                                                         \
      fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);      \
    }                                                                               \
  } while (0)

#define CHECK_EQ(a, b)                                                              \
  do {                                                                              \
    long long link_a_ = (long long)(a), link_b_ = (long long)(b);                   \
    link_test_checks++;                                                             \
    if (link_a_ != link_b_) {                                                       \
      link_test_failures++;                                                         \
      fprintf(stderr, "%s:%d: %s == %s failed: %lld != %lld\n", __FILE__, __LINE__, \
              #a, #b, link_a_, link_b_);                                            \
    }                                                                               \
  } while (0)

#define LINK_TEST_EXIT(name)                                                        \
  (printf("%s: %d checks, %d failures\n", (name), link_test_checks, link_test_failures), \
   link_test_failures == 0 ? 0 : 1)

#endif
