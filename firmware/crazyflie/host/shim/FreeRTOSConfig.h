/* SPDX-License-Identifier: GPL-3.0-or-later */
/* FreeRTOS configuration for the host (POSIX port) builds of Bitcraze's code: the Crazyflie's
 * src/config/FreeRTOSConfig.h where it matters to that code (1 ms tick, six priorities, mutexes,
 * notifications, static allocation, its M2T/T2M macros, cfassert.h), the POSIX port's needs elsewhere
 * (docs/crazyflie.md §9.2; the port's caveats: §9.4). */
#ifndef FREERTOS_CONFIG_H
#define FREERTOS_CONFIG_H

#include <stdint.h>

#include "config.h"
#include "cfassert.h"

#define configUSE_PREEMPTION 1
/* cf-hostapp sets it to 1 (host_platform.c: the idle task sleeps instead of spinning). */
#ifndef configUSE_IDLE_HOOK
#define configUSE_IDLE_HOOK 0
#endif
#define configUSE_TICK_HOOK 0
#define configTICK_RATE_HZ_RAW 1000
#define configTICK_RATE_HZ ((TickType_t)configTICK_RATE_HZ_RAW)
#define configMINIMAL_STACK_SIZE ((unsigned short)PTHREAD_STACK_MIN_WORDS)
#define PTHREAD_STACK_MIN_WORDS 4096
#define configTOTAL_HEAP_SIZE ((size_t)(4 * 1024 * 1024))
#define configMAX_TASK_NAME_LEN 10
#define configUSE_16_BIT_TICKS 0
#define configIDLE_SHOULD_YIELD 1
#define configUSE_CO_ROUTINES 0
#define configCHECK_FOR_STACK_OVERFLOW 0
#define configUSE_TASK_NOTIFICATIONS 1
#define configUSE_TIMERS 1
#define configTIMER_TASK_PRIORITY 1
#define configTIMER_QUEUE_LENGTH 20
#define configTIMER_TASK_STACK_DEPTH (configMINIMAL_STACK_SIZE * 4)
#define configUSE_MALLOC_FAILED_HOOK 0
#define configMAX_PRIORITIES 6
#define configUSE_MUTEXES 1
#define configUSE_RECURSIVE_MUTEXES 1
#define configUSE_COUNTING_SEMAPHORES 1
#define configSUPPORT_STATIC_ALLOCATION 1
#define configSUPPORT_DYNAMIC_ALLOCATION 1
#define configQUEUE_REGISTRY_SIZE 10
#define configUSE_APPLICATION_TASK_TAG 1

#define INCLUDE_vTaskPrioritySet 1
#define INCLUDE_uxTaskPriorityGet 1
#define INCLUDE_vTaskDelete 1
#define INCLUDE_vTaskSuspend 1
#define INCLUDE_vTaskDelayUntil 1
#define INCLUDE_vTaskDelay 1
#define INCLUDE_xTaskGetSchedulerState 1
#define INCLUDE_xTaskGetCurrentTaskHandle 1
#define INCLUDE_uxTaskGetStackHighWaterMark 1
#define INCLUDE_xTaskGetIdleTaskHandle 1

#define M2T(X) ((unsigned int)(X))
#define F2T(X) ((unsigned int)((configTICK_RATE_HZ / (X))))
#define T2M(X) ((unsigned int)(X))
#define S2T(X) ((portTickType)((X) * configTICK_RATE_HZ))
#define T2S(X) ((X) / (float)configTICK_RATE_HZ)

void vAssertCalled(const char *file, unsigned long line);
#define configASSERT(x) \
  if ((x) == 0) vAssertCalled(__FILE__, __LINE__)

#endif
