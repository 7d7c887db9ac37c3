# SPDX-License-Identifier: GPL-3.0-or-later
"""Flash the Crazyflie app (``make cf-flash DUT=radio://…``: build/crazyflie/core/cf2.bin) with
cflib's bootloader over a Crazyradio, as Bitcraze's ``cfloader flash <bin> stm32-fw`` does: a warm
boot through the URI into the bootloader, the image written to the STM32, then a reset into the
firmware.

``python -m hil.crazyflie.flash <uri> <cf2.bin>``: exit status 1 with one line saying why when the
URI is not a radio DUT, the image is missing, no Crazyradio is attached, or flashing fails.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Protocol

from cflib.bootloader import Bootloader, Target
from cflib.drivers.crazyradio import get_serials

from hil.dut.base import DutError
from hil.dut.registry import resolve

STM32_FIRMWARE = Target("cf2", "stm32", "fw", [], [])
"""cfloader's ``stm32-fw`` target: a .bin flashes the STM32 application."""


class FlashError(RuntimeError):
    """Flashing could not start or did not finish; the message says why."""


class BootloaderLike(Protocol):
    """The part of cflib.bootloader.Bootloader used here."""

    def flash_full(self, cf: None, filename: str, warm: bool, targets: list[Target],
                   progress_cb: Callable[[str, int], None]) -> None: ...


def _progress(message: str, percent: int) -> None:
    print(f"cf-flash: {message} {percent} %", flush=True)


def flash(uri: str, image: Path, *, bootloader: Callable[[str], BootloaderLike] = Bootloader,
          radios: Callable[[], Sequence[str]] = get_serials,
          progress: Callable[[str, int], None] = _progress) -> None:
    """Writes image to the Crazyflie at uri (a radio DUT); FlashError when it cannot."""
    try:
        kind = resolve(uri)
    except DutError as error:
        raise FlashError(str(error)) from None
    if kind.name != "radio":
        raise FlashError(f"cf-flash: DUT={uri!r} is a {kind.name} DUT; flashing needs a Crazyradio URI "
                         "(DUT=radio://<n>/<channel>/<rate>/<address>)")
    if not image.is_file():
        raise FlashError(f"cf-flash: {image} does not exist; build it with `make cf-app`")
    try:
        attached = radios()
    except Exception as error:  # pyusb raises NoBackendError and USBError (no libusb, no access)
        raise FlashError(f"cf-flash: cannot look for a Crazyradio on USB: {error}") from None
    if not attached:
        raise FlashError("cf-flash: no Crazyradio is attached (cflib found none on USB); plug one in "
                         "and check its USB permissions (Bitcraze's udev rules)")
    try:
        bootloader(uri).flash_full(None, str(image), True, [STM32_FIRMWARE], progress_cb=progress)
    except Exception as error:  # cflib's bootloader raises plain Exception for every failure
        raise FlashError(f"cf-flash: flashing {image} to {uri} failed: {error}") from None


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 2:
        print("usage: python -m hil.crazyflie.flash <radio://…> <cf2.bin>", file=sys.stderr)
        return 2
    try:
        flash(args[0], Path(args[1]))
    except FlashError as error:
        print(error, file=sys.stderr)
        return 1
    print(f"cf-flash: {args[1]} flashed to {args[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
