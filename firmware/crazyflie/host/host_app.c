/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cf-hostapp: the bench's Crazyflie app (firmware/crazyflie/app/src, the core way) with
 * crazyflie-firmware's Loco deck driver, TDoA engine, Kalman estimator and CRTP stack, on
 * FreeRTOS's POSIX port in real time, reached over UDP as cflib reaches a Crazyflie (hostapp.mk
 * lists what runs; docs/crazyflie.md §13).
 *
 *   cf-hostapp [--port N] [--radio-id 0xNN] [--seed N] [--exit-on-stdin-eof]
 *
 * Binds 127.0.0.1, port 19850 by default (--port 0: a free one), and prints one line on stdout
 * once every service is up (a packet that came earlier could find its port without a handler, and
 * crtp.c drops those: cflib, which does not retry its memory query, would then never connect):
 *     cf-hostapp ready udp://127.0.0.1:<port> radio-id 0x<id>
 * (the form cf-sitl prints, firmware/sitl/main.c). --seed is accepted and ignored, as on a
 * Crazyflie the app seeds its IMU's noise with its radio address (link_task.c).
 * --exit-on-stdin-eof: exits (code 0) when stdin reaches end of file, so the bench, which holds the
 * pipe, takes the process with it however it ends.
 *
 * Start-up in system.c's order (systemTask, comm.c's commInit): CRTP with the UDP link, the
 * worker, the CRTP and platform services (with the app channel), log, param, the commander, the
 * Kalman task, the memory subsystem, the Loco deck's driver (forced, as CONFIG_DECK_FORCE="bcLoco"
 * forces it on the drone), the estimator, the memory's CRTP service (which closes the memory
 * registrations), the stabilizer shim and the app task (app_handler.c: priority 3 as app-config
 * sets it); then systemStart (the worker runs in its own task, worker.c).
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "FreeRTOS.h"
#include "task.h"

#include "commander.h"
#include "config.h"
#include "crtp.h"
#include "crtpservice.h"
#include "deck_core.h"
#include "estimator.h"
#include "estimator_kalman.h"
#include "log.h"
#include "crtp_mem.h"
#include "mem.h"
#include "param.h"
#include "param_task.h"
#include "platformservice.h"
#include "system.h"
#include "worker.h"

#include "host_link.h"
#include "host_platform.h"
#include "host_stabilizer.h"

#define DEFAULT_PORT 19850u
#define DEFAULT_RADIO_ID 0xE7u
#define APP_PRIORITY 3                                 /* app-config: CONFIG_APP_PRIORITY */
#define APP_STACK_WORDS (4 * configMINIMAL_STACK_SIZE) /* the POSIX port's pthreads need more than 1024 */
#define STDIN_POLL_MS 100

extern const DeckDriver *driver_dwm1000_deck;
void appMain(void); /* link_task.c */

static int bound_port;
static unsigned long radio_id = DEFAULT_RADIO_ID;

static void app_task(void *arg)
{
  (void)arg;
  systemWaitStart();
  appMain();
}

static void system_task(void *arg)
{
  (void)arg;
  crtpInit();
  workerInit();
  crtpSetLink(host_link_ops());
  crtpserviceInit();
  platformserviceInit();
  logInit();
  paramInit();
  commanderInit();
  estimatorKalmanTaskInit();
  memInit();
  driver_dwm1000_deck->init(NULL);
  stateEstimatorInit(StateEstimatorTypeKalman);
  crtpMemInit();
  host_stabilizer_init();
  xTaskCreate(app_task, "app", APP_STACK_WORDS, NULL, APP_PRIORITY, NULL);
  host_platform_started();
  printf("cf-hostapp ready udp://127.0.0.1:%d radio-id 0x%02lx\n", bound_port, radio_id);
  fflush(stdout);
  vTaskDelete(NULL);
}

static void stdin_task(void *arg)
{
  (void)arg;
  for (;;) {
    struct pollfd p = {.fd = STDIN_FILENO, .events = POLLIN};
    if (poll(&p, 1, 0) > 0) {
      char buf[256];
      ssize_t n = read(STDIN_FILENO, buf, sizeof(buf));
      if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN)) {
        exit(0);
      }
    }
    vTaskDelay(M2T(STDIN_POLL_MS));
  }
}

static unsigned long number(const char *flag, const char *text, unsigned long max)
{
  char *end = NULL;
  errno = 0;
  unsigned long v = strtoul(text, &end, 0);
  if (errno != 0 || end == text || *end != '\0' || v > max) {
    fprintf(stderr, "cf-hostapp: %s %s: not a number up to %lu\n", flag, text, max);
    exit(2);
  }
  return v;
}

int main(int argc, char **argv)
{
  unsigned long port = DEFAULT_PORT;
  bool exit_on_eof = false;
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    if (strcmp(a, "--exit-on-stdin-eof") == 0) {
      exit_on_eof = true;
    } else if (i + 1 < argc && strcmp(a, "--port") == 0) {
      port = number(a, argv[++i], 65535ul);
    } else if (i + 1 < argc && strcmp(a, "--radio-id") == 0) {
      radio_id = number(a, argv[++i], 255ul);
    } else if (i + 1 < argc && strcmp(a, "--seed") == 0) {
      (void)number(a, argv[++i], 0xFFFFFFFFul); /* cf-sitl's flag: the app seeds its IMU itself */
    } else {
      fprintf(stderr, "usage: cf-hostapp [--port N] [--radio-id 0xNN] [--seed N] [--exit-on-stdin-eof]\n");
      return 2;
    }
  }
  host_platform_init((uint8_t)radio_id);
  bound_port = host_link_open((uint16_t)port);
  if (bound_port < 0) {
    fprintf(stderr, "cf-hostapp: cannot bind 127.0.0.1:%lu: %s\n", port, strerror(errno));
    return 1;
  }
  xTaskCreate(system_task, SYSTEM_TASK_NAME, SYSTEM_TASK_STACKSIZE, NULL, SYSTEM_TASK_PRI, NULL);
  if (exit_on_eof) {
    xTaskCreate(stdin_task, "stdin", configMINIMAL_STACK_SIZE, NULL, 0, NULL);
  }
  vTaskStartScheduler();
  return 1;
}
