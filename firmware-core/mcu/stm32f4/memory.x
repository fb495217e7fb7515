/* STM32F407VG: 1 MiB flash, 128 KiB SRAM (SRAM1 + SRAM2, contiguous), and
   64 KiB core-coupled RAM that no DMA reaches. cortex-m-rt puts .data, .bss
   and the stack in RAM; CCMRAM is declared for whoever wants it. */
MEMORY
{
  FLASH  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM    : ORIGIN = 0x20000000, LENGTH = 128K
  CCMRAM : ORIGIN = 0x10000000, LENGTH = 64K
}
