/* SPDX-License-Identifier: GPL-3.0-or-later */
/* CRC-32 as zlib and IEEE 802.3 define it (reflected polynomial 0xEDB88320, initial value and
 * final XOR 0xFFFFFFFF). Chainable: link_crc32(link_crc32(0, a), b) == CRC of a followed by b,
 * the same as Python's zlib.crc32(b, zlib.crc32(a)). */
#ifndef LINK_CRC32_H
#define LINK_CRC32_H

#include <stddef.h>
#include <stdint.h>

uint32_t link_crc32(uint32_t crc, const uint8_t *data, size_t len);

#endif
