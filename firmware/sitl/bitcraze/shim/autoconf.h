/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Host shim for the autoconf.h that `make cf2_defconfig` generates in crazyflie-firmware: empty,
 * so every CONFIG_* option Bitcraze's estimator and TDoA sources test is off, which is the stock
 * Crazyflie 2.1 build's choice for all of them (no LPS longer range, no TDoA3 hybrid mode, no
 * general-purpose Kalman tuning, the integrator outlier filter). */
#ifndef SITL_BITCRAZE_AUTOCONF_H
#define SITL_BITCRAZE_AUTOCONF_H
#endif
