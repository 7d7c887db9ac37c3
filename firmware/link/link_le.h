/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Little-endian fields of n bytes (n <= 8), the byte order of CRTP and of the link frames. */
#ifndef LINK_LE_H
#define LINK_LE_H

#include <stdint.h>

static inline uint64_t link_le_get(const uint8_t *p, unsigned n)
{
  uint64_t v = 0;
  for (unsigned k = 0; k < n; k++) {
    v |= (uint64_t)p[k] << (8u * k);
  }
  return v;
}

static inline void link_le_put(uint8_t *p, uint64_t v, unsigned n)
{
  for (unsigned k = 0; k < n; k++) {
    p[k] = (uint8_t)(v >> (8u * k));
  }
}

#endif
