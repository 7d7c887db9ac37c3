/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The tables crazyflie-firmware gathers in its linker script (tools/make/F405/linker/
 * sections_FLASH.ld: the log, param, deck driver, deck backend and event-trigger entries of every
 * file, each a static array in a section of its own, walked from _x_start to _x_stop), for the host
 * build of the app (hostapp.mk). INSERTed into the host's default script, so everything else is
 * laid out as usual. SUBALIGN(8): the x86-64 ABI aligns every array of 16 bytes or more to 16
 * bytes, which would pad between two groups whose entries (24 or 40 bytes) do not fill 16; the
 * walkers need the entries back to back, as on the Cortex-M4 (4-byte alignment, no padding).
 * Writable: the param entries are not const (param.h). */
SECTIONS
{
  /* param_logic.c's paramGetDefault finds a param's default value through the STM32 image's
   * bounds (its initial-data copy in flash); the host image has no such copy: every bound is 0,
   * so a default reads 0. */
  _sdata = 0;
  _edata = 0;
  _sidata = 0;
  _stext = 0;
  _etext = 0;
  .cf_tables : SUBALIGN(8)
  {
    . = ALIGN(8);
    _param_start = .;
    KEEP(*(.param))
    KEEP(*(SORT(.param.*)))
    _param_stop = .;
    . = ALIGN(8);
    _log_start = .;
    KEEP(*(.log))
    KEEP(*(SORT(.log.*)))
    _log_stop = .;
    . = ALIGN(8);
    _deckDriver_start = .;
    KEEP(*(.deckDriver))
    KEEP(*(SORT(.deckDriver.*)))
    _deckDriver_stop = .;
    . = ALIGN(8);
    _deckBackend_start = .;
    KEEP(*(.deckBackend))
    KEEP(*(SORT(.deckBackend.*)))
    _deckBackend_stop = .;
    . = ALIGN(8);
    _eventtrigger_start = .;
    KEEP(*(.eventtrigger))
    KEEP(*(SORT(.eventtrigger.*)))
    _eventtrigger_stop = .;
  }
}
INSERT AFTER .data;
