/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Bitcraze's Loco receive path on the host, made a test: locodeck.c,
 * the TDoA3 tag, the TDoA engine and libdw1000 from the pinned firmware on FreeRTOS's POSIX
 * port, the fake DW1000 under the deck shim (host_deck.h). An injector task below the LPS
 * task's priority runs the driver's own init, then paces the frames of argv[1] by their times
 * and raises locodeck's EXTI callback (the shim's edge detector), which wakes uwbTask
 * (docs/crazyflie.md §9.2). FreeRTOS's POSIX port ticks in real time, so a run lasts as long as
 * its frames, and the callback runs from a task (docs/crazyflie.md §9.4).
 *
 * Input (argv[1]): one frame a line, "<t_ns> <rx_ticks> <hex>" (t_ns from the first frame on).
 * Output (stdout), in order:
 *   F <i> <0|1>                               frame i injected (1) or refused by the chip (0)
 *   P <i> <anchor> <rx_ticks> <tx_ticks> <ms> tdoaEngineProcessPacketFiltered got frame i
 *   M <i> <anchor A> <anchor B> <distanceDiff %a>   estimatorEnqueue got a TDoA measurement
 *   END <frames> <injected> <refused>
 * The engine's inputs are taken with the linker's --wrap; nothing of Bitcraze's is changed. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "FreeRTOS.h"
#include "deck.h"
#include "estimator.h"
#include "host_deck.h"
#include "task.h"
#include "tdoaEngine.h"

#define MAX_FRAMES 20000u
#define INJECT_TRIES 50 /* 1 ms apart */

typedef struct {
  uint64_t t_ns, rx_ticks;
  uint8_t len;
  uint8_t data[FAKE_DW1000_FRAME_MAX];
} frame_t;

static frame_t *frames;
static size_t frame_count;
static long current = -1; /* the frame the chip holds, for the records */

extern const DeckDriver *driver_dwm1000_deck;

bool __real_tdoaEngineProcessPacketFiltered(tdoaEngineState_t *engineState, tdoaAnchorContext_t *anchorCtx,
                                            const int64_t txAn_in_cl_An, const int64_t rxAn_by_T_in_cl_T,
                                            const bool doExcludeId, const uint8_t excludedId);
bool __wrap_tdoaEngineProcessPacketFiltered(tdoaEngineState_t *engineState, tdoaAnchorContext_t *anchorCtx,
                                            const int64_t txAn_in_cl_An, const int64_t rxAn_by_T_in_cl_T,
                                            const bool doExcludeId, const uint8_t excludedId);

bool __wrap_tdoaEngineProcessPacketFiltered(tdoaEngineState_t *engineState, tdoaAnchorContext_t *anchorCtx,
                                            const int64_t txAn_in_cl_An, const int64_t rxAn_by_T_in_cl_T,
                                            const bool doExcludeId, const uint8_t excludedId)
{
  printf("P %ld %u %" PRId64 " %" PRId64 " %" PRIu32 "\n", current, (unsigned)anchorCtx->anchorInfo->id,
         rxAn_by_T_in_cl_T, txAn_in_cl_An, anchorCtx->currentTime_ms);
  return __real_tdoaEngineProcessPacketFiltered(engineState, anchorCtx, txAn_in_cl_An, rxAn_by_T_in_cl_T,
                                                doExcludeId, excludedId);
}

/* estimator.c: the measurements the Kalman filter would get. */
void estimatorEnqueue(const measurement_t *measurement)
{
  if (measurement->type == MeasurementTypeTDOA) {
    const tdoaMeasurement_t *m = &measurement->data.tdoa;
    printf("M %ld %u %u %a\n", current, m->anchorIds[0], m->anchorIds[1], (double)m->distanceDiff);
  }
}

static int hex_nibble(char c)
{
  if (c >= '0' && c <= '9') {
    return c - '0';
  }
  if (c >= 'a' && c <= 'f') {
    return c - 'a' + 10;
  }
  return -1;
}

static void read_frames(const char *path)
{
  FILE *in = fopen(path, "r");
  if (in == NULL) {
    perror(path);
    exit(2);
  }
  frames = calloc(MAX_FRAMES, sizeof *frames);
  if (frames == NULL) {
    perror("calloc");
    exit(2);
  }
  char hex[2 * FAKE_DW1000_FRAME_MAX + 2];
  uint64_t t, rx;
  while (frame_count < MAX_FRAMES && fscanf(in, "%" SCNu64 " %" SCNu64 " %251s", &t, &rx, hex) == 3) {
    frame_t *f = &frames[frame_count++];
    f->t_ns = t;
    f->rx_ticks = rx;
    size_t n = strlen(hex) / 2;
    for (size_t i = 0; i < n; i++) {
      int hi = hex_nibble(hex[2 * i]), lo = hex_nibble(hex[2 * i + 1]);
      if (hi < 0 || lo < 0) {
        fprintf(stderr, "%s: frame %zu: bad hex\n", path, frame_count);
        exit(2);
      }
      f->data[i] = (uint8_t)(hi << 4 | lo);
    }
    f->len = (uint8_t)n;
  }
  fclose(in);
}

static void injector(void *arg)
{
  (void)arg;
  driver_dwm1000_deck->init(NULL);
  vTaskDelay(M2T(100)); /* uwbTask starts the TDoA3 tag, which turns the receiver on */
  unsigned injected = 0, refused = 0;
  TickType_t start = xTaskGetTickCount();
  uint64_t t0 = frame_count ? frames[0].t_ns : 0;
  for (size_t i = 0; i < frame_count; i++) {
    TickType_t due = start + (TickType_t)((frames[i].t_ns - t0) / 1000000u);
    TickType_t now = xTaskGetTickCount();
    if (due > now) {
      vTaskDelay(due - now);
    }
    bool ok = false;
    for (int tries = 0; !ok && tries < INJECT_TRIES; tries++) {
      taskENTER_CRITICAL();
      current = (long)i;
      fake_dw1000_set_time(&host_dw1000, frames[i].rx_ticks);
      ok = fake_dw1000_inject_rx(&host_dw1000, frames[i].data, frames[i].len, frames[i].rx_ticks);
      taskEXIT_CRITICAL();
      if (ok) {
        host_deck_poll_irq();
      } else {
        vTaskDelay(1);
      }
    }
    printf("F %zu %d\n", i, ok);
    injected += ok;
    refused += !ok;
  }
  vTaskDelay(M2T(50));
  printf("END %zu %u %u\n", frame_count, injected, refused);
  fflush(stdout);
  exit(refused == 0 ? 0 : 1);
}

int main(int argc, char **argv)
{
  if (argc != 2) {
    fprintf(stderr, "usage: %s FRAMES\n", argv[0]);
    return 2;
  }
  read_frames(argv[1]);
  setvbuf(stdout, NULL, _IOFBF, 1 << 16);
  fake_dw1000_init(&host_dw1000);
  xTaskCreate(injector, "inject", 4 * configMINIMAL_STACK_SIZE, NULL, LPS_DECK_TASK_PRI - 1, NULL);
  vTaskStartScheduler();
  return 1;
}
