/* MPS2-AN386 (QEMU): 4 MiB code memory at 0, 4 MiB RAM at 0x20000000.
   The last 4 KiB of the code memory are the key flash area: the
   provisioning step writes the key block there (scripts/mcu-qemu.sh loads
   it with QEMU's loader device); the firmware image never holds keys.
   At 0x003F0000 are the policy storage: two 16 KiB "sectors" (the
   STM32F407's sector size) that stand in for its flash sectors 1 and 2.
   QEMU's code memory is RAM, so the firmware's RAM-backed NorFlash
   (src/storage.rs) writes it; a system reset keeps it (QEMU reloads only
   the ELF's own segments and the loader's key block), so a second boot
   finds the policy. At 0x003F8000 are two 4 KiB "sectors" of the boot
   counter (firmware_core::boot_count), the count of boots mixed into the
   session entropy. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M - 64K
  STORAGE : ORIGIN = 0x003F0000, LENGTH = 32K
  BOOTS : ORIGIN = 0x003F8000, LENGTH = 8K
  KEYS  : ORIGIN = 0x003FF000, LENGTH = 4K
  RAM : ORIGIN = 0x20000000, LENGTH = 4M
}

__storage_start = ORIGIN(STORAGE);
__storage_end = ORIGIN(STORAGE) + LENGTH(STORAGE);
__boots_start = ORIGIN(BOOTS);
__boots_end = ORIGIN(BOOTS) + LENGTH(BOOTS);
/* Where the firmware reads the key block. */
__keys_start = ORIGIN(KEYS);
