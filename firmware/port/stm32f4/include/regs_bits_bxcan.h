/* SPDX-License-Identifier: MIT */
/*
 * regs_bits_bxcan.h - bit positions of the bxCAN registers (RM0090 32.9)
 * that the pure arithmetic in bxcan_calc.c needs. Only numbers, no
 * addresses: this header is safe to include in the native unit tests, while
 * stm32f4_regs.h (addresses) is not.
 */
#ifndef SWIPENAV_REGS_BITS_BXCAN_H
#define SWIPENAV_REGS_BITS_BXCAN_H

#define BXCAN_BTR_BRP_MASK 0x3FFu
#define BXCAN_BTR_TS1_POS  16u
#define BXCAN_BTR_TS2_POS  20u
#define BXCAN_BTR_SJW_POS  24u
#define BXCAN_BTR_LBKM     (1u << 30)
#define BXCAN_BTR_SILM     (1u << 31)

/* 32-bit filter register layout (fig. 341) */
#define BXCAN_F32_STID_POS 21u
#define BXCAN_F32_IDE      (1u << 2)
#define BXCAN_F32_RTR      (1u << 1)
/* 16-bit filter register layout (fig. 341) */
#define BXCAN_F16_STID_POS 5u
#define BXCAN_F16_RTR      (1u << 4)
#define BXCAN_F16_IDE      (1u << 3)

/* TIxR / RIxR (32.9.3) */
#define BXCAN_MB_STID_POS  21u
#define BXCAN_MB_IDE       (1u << 2)
#define BXCAN_MB_RTR       (1u << 1)

/* CAN_ESR (32.9.2) */
#define BXCAN_ESR_EWGF     (1u << 0)
#define BXCAN_ESR_EPVF     (1u << 1)
#define BXCAN_ESR_BOFF     (1u << 2)
#define BXCAN_ESR_TEC_POS  16u
#define BXCAN_ESR_REC_POS  24u

#endif
