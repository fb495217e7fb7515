/* MPS2-AN386 (QEMU): 4 MiB code at 0, 4 MiB RAM at 0x20000000. The last
   4 KiB of the code area are the key flash area: the provisioning step
   writes the key block there (scripts/mcu-qemu.sh loads it with QEMU's
   loader device); the firmware image never holds keys. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M - 4K
  KEYS  : ORIGIN = 0x003FF000, LENGTH = 4K
  RAM : ORIGIN = 0x20000000, LENGTH = 4M
}

/* Where the firmware reads the key block. */
__keys_start = ORIGIN(KEYS);
