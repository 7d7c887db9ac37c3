/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The harness's fixed inputs generated from the project's fixtures and emulator by hil/pil/inputs.py
 * (build/fw/pil/pil_inputs.c); the 5-drone and 3-D formations come from fc_test_tables. */
#ifndef PIL_INPUTS_H
#define PIL_INPUTS_H

#include <stddef.h>
#include <stdint.h>

#include "fc_test_tables.h"

/* fixtures/formations/seven.toml: Zhao's 7-agent formation with the exact stress. */
extern const fc_test_formation_t pil_seven;
/* A TDoA3 frame (MAC header + payload, no FCS) with pil_tdoa3_remotes remote entries and the LPP
 * anchor position, as the emulated world delivers it to the DUT. */
extern const uint8_t pil_tdoa3_frame[];
extern const size_t pil_tdoa3_frame_len;
extern const uint8_t pil_tdoa3_remotes;
/* The 35-byte thesis P2P frame of agent 0x17 at (1, 0, 1.5). */
extern const uint8_t pil_p2p_frame[];
extern const size_t pil_p2p_frame_len;

#endif
