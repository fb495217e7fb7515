/* STM32F407VG: 1 MiB flash, 128 KiB SRAM (SRAM1 + SRAM2, contiguous), and
   64 KiB core-coupled RAM that no DMA reaches. cortex-m-rt puts .data, .bss
   and the stack in RAM; CCMRAM is declared for whoever wants it.

   Flash sectors 1 and 2 (16 KiB each, 0x08004000-0x0800BFFF) hold the
   node's two policy slots (src/flash.rs), sector 3 (0x0800C000-0x0800FFFF)
   the key block the provisioning step writes. The vector table must stay
   at the boot address in sector 0, so .text (and everything after it)
   starts at sector 4: nothing the linker places can land in the slots or
   the keys, and flashing a new firmware leaves them alone. */
MEMORY
{
  FLASH  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM    : ORIGIN = 0x20000000, LENGTH = 128K
  CCMRAM : ORIGIN = 0x10000000, LENGTH = 64K
}

/* Sector 0 (vector table), sectors 1-2 (policy slots), sector 3 (keys),
   then code. */
__keys_start = ORIGIN(FLASH) + 48K;
_stext = ORIGIN(FLASH) + 64K;
