/* MPS2-AN386 (QEMU): 4 MiB code memory at 0, 4 MiB RAM at 0x20000000.
   The last 32 KiB of the code memory are the policy storage: two 16 KiB
   "sectors" (the STM32F407's sector size) that stand in for its flash
   sectors 1 and 2. QEMU's code memory is RAM, so the firmware's RAM-backed
   NorFlash (src/storage.rs) writes it; a system reset keeps it (QEMU
   reloads only the ELF's own segments), so a second boot finds the policy. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M - 32K
  STORAGE : ORIGIN = 0x003F8000, LENGTH = 32K
  RAM : ORIGIN = 0x20000000, LENGTH = 4M
}

__storage_start = ORIGIN(STORAGE);
__storage_end = ORIGIN(STORAGE) + LENGTH(STORAGE);
