/* SPDX-License-Identifier: GPL-3.0-or-later */
/* assertFail for Bitcraze's sources on the host (the firmware's is in src/utils/src/cfassert.c,
 * which stops the motors and halts): a failed ASSERT in Bitcraze's estimator is a bug, so
 * cf-sitl says where and aborts. */
#include <stdio.h>
#include <stdlib.h>

#include "cfassert.h"

void assertFail(char *exp, char *file, int line)
{
  fprintf(stderr, "cf-sitl: Bitcraze ASSERT(%s) failed at %s:%d\n", exp, file, line);
  abort();
}
