/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The host app's stabilizer (host_stabilizer.c): what stabilizer.c and the sensors task do for the
 * estimator on a Crazyflie, without the controller and the motors. */
#ifndef HOST_STABILIZER_H
#define HOST_STABILIZER_H

/* The sensors' filters; creates the 1 kHz task (stabilizer.c's priority). */
void host_stabilizer_init(void);

#endif
