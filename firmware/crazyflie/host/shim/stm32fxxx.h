/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Host stand-in for the STM32 standard peripheral header: only the types and constants
 * locodeck.c and the deck API headers name (EXTI set-up, SPI prescalers; docs/crazyflie.md §9.2). */
#ifndef STM32FXXX_H_
#define STM32FXXX_H_

#include <stdint.h>

typedef enum { DISABLE = 0, ENABLE = 1 } FunctionalState;
typedef struct GPIO_TypeDef GPIO_TypeDef; /* deck_constants.h names it; never used here */
/* motors.h (through platform.h) names these; never used on the host. */
typedef struct TIM_TypeDef TIM_TypeDef;
typedef struct DMA_Stream_TypeDef DMA_Stream_TypeDef;
typedef struct TIM_OCInitTypeDef TIM_OCInitTypeDef;

typedef enum { EXTI_Mode_Interrupt = 0x00, EXTI_Mode_Event = 0x04 } EXTIMode_TypeDef;
typedef enum { EXTI_Trigger_Rising = 0x08, EXTI_Trigger_Falling = 0x0C } EXTITrigger_TypeDef;

typedef struct {
  uint32_t EXTI_Line;
  EXTIMode_TypeDef EXTI_Mode;
  EXTITrigger_TypeDef EXTI_Trigger;
  FunctionalState EXTI_LineCmd;
} EXTI_InitTypeDef;

#define EXTI_Line5 ((uint32_t)0x00020)
#define EXTI_Line11 ((uint32_t)0x00800)
#define EXTI_PortSourceGPIOB ((uint8_t)0x01)
#define EXTI_PortSourceGPIOC ((uint8_t)0x02)
#define EXTI_PinSource5 ((uint8_t)0x05)
#define EXTI_PinSource11 ((uint8_t)0x0B)

#define SPI_BaudRatePrescaler_2 ((uint16_t)0x0000)
#define SPI_BaudRatePrescaler_4 ((uint16_t)0x0008)
#define SPI_BaudRatePrescaler_8 ((uint16_t)0x0010)
#define SPI_BaudRatePrescaler_16 ((uint16_t)0x0018)
#define SPI_BaudRatePrescaler_32 ((uint16_t)0x0020)
#define SPI_BaudRatePrescaler_64 ((uint16_t)0x0028)
#define SPI_BaudRatePrescaler_128 ((uint16_t)0x0030)
#define SPI_BaudRatePrescaler_256 ((uint16_t)0x0038)

/* estimator.c asks the Cortex-M's SCB whether it runs in an interrupt: on the host, never (the
 * deck's interrupt callback runs from a task, docs/crazyflie.md §9.4). */
typedef struct {
  volatile uint32_t ICSR;
} host_scb_t;
extern host_scb_t host_scb;
#define SCB (&host_scb)
#ifndef SCB_ICSR_VECTACTIVE_Msk
#define SCB_ICSR_VECTACTIVE_Msk 0x1FFUL
#endif

void SYSCFG_EXTILineConfig(uint8_t port_source, uint8_t pin_source);
void EXTI_Init(EXTI_InitTypeDef *init);
/* The app's fake DW1000 bus raises the Loco IRQ line in software (host_deck.c: the line's handler). */
void EXTI_GenerateSWInterrupt(uint32_t EXTI_Line);

#endif
