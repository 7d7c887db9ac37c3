/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "link_crc32.h"

uint32_t link_crc32(uint32_t crc, const uint8_t *data, size_t len)
{
  uint32_t c = ~crc;
  for (size_t i = 0; i < len; i++) {
    c ^= data[i];
    for (int bit = 0; bit < 8; bit++) {
      c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
  }
  return ~c;
}
