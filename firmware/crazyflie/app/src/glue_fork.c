/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The fork way: the firmware under test (CRAZYFLIE_BASE) brings its own formation code, which runs
 * in its Loco event handler on the frames the fake DW1000 delivers and transmits through it; its
 * setpoints reach the bench through setpoint capture. The app adds nothing here. */
#include "app_glue.h"

uint16_t app_glue_caps(void)
{
  return 0;
}

void app_glue_init(uint8_t radio_id)
{
  (void)radio_id;
}

void app_glue_uwb_event(const uint8_t *frame, size_t len, uint64_t now_us)
{
  (void)frame;
  (void)len;
  (void)now_us;
}

size_t app_glue_p2p_tx(uint64_t now_us, uint8_t *buf, size_t cap)
{
  (void)now_us;
  (void)buf;
  (void)cap;
  return 0;
}

bool app_glue_table(const uint8_t *blob, size_t len, int8_t *status)
{
  (void)blob;
  (void)len;
  (void)status;
  return false;
}

bool app_glue_ideal(const float pos[3], const float vel[3], uint64_t now_us)
{
  (void)pos;
  (void)vel;
  (void)now_us;
  return false;
}
