# SPDX-License-Identifier: GPL-3.0-or-later
"""The Crazyflie app (firmware/crazyflie/): its two cf2 builds, its size budget and its flashing.

`make test` builds both ways first (`make cf-app-size`, FW_TEST_TARGETS); the tests here read the
linked images: every --wrap reaches its wrapper and every wrapper the real function (the app's
partial links must not wrap twice), no code outside motors.c reaches a motor output, the sensors
task reads the IMU through the wrappers while the BMI088 self-tests read the real chip, the fc.* and
hil.* groups are linked in the way that has them. Also the fc.* names against cf-sitl's, the size
budget's loader and report, and hil/crazyflie/flash.py against a fake of cflib's bootloader (no
hardware). Nothing here runs the firmware.
"""

from __future__ import annotations

import re
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import ClassVar

import pytest
from cflib.bootloader import Target

from emulator.errors import FixtureError
from hil.crazyflie import flash as cf_flash
from hil.crazyflie.size import SizeBudget, load_size_budget, memories, parse_size_a, report

ROOT = Path(__file__).resolve().parents[2]
BUDGET = ROOT / "fixtures" / "budgets" / "crazyflie" / "size.toml"
BUILD = ROOT / "build" / "crazyflie"
WAYS = ("core", "fork")
WRAPPED = ("spiExchange", "digitalRead", "digitalWrite", "commanderSetSetpoint",
           "motorsSetRatio", "motorsBeep", "motorsTest", "motorsStop",
           "bmi088_get_gyro_data", "bmi088_get_accel_data")
IMU_READS = ("bmi088_get_gyro_data", "bmi088_get_accel_data")
MOTOR_ENTRIES = ("motorsSetRatio", "motorsBeep", "motorsTest", "motorsStop")
# motors.c's own calls, which --wrap cannot see (a definition in the same object): motorsInit's
# motorsStop at boot, and motorsStop's motorsSetRatio(stop ratio 0).
MOTORS_C_INTERNAL = {("motorsInit", "motorsStop"), ("motorsStop", "motorsSetRatio")}
_FUNCTION = re.compile(r"^[0-9a-f]+ <([^>]+)>:$")
_BRANCH = re.compile(r"\s(?:bl|b)(?:\.[nw])?\s+[0-9a-f]+ <([^+>]+)>$")


def elf(way: str) -> Path:
    path = BUILD / way / "cf2.elf"
    if not path.is_file():
        pytest.fail(f"{path} is missing: build it with `make cf-app` (make test does, before pytest)")
    return path


def calls(path: Path) -> set[tuple[str, str]]:
    """(caller, callee) of every direct call or branch to a function start in the image."""
    command = ["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", str(path)]
    out = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    pairs: set[tuple[str, str]] = set()
    caller = ""
    for line in out.splitlines():
        start = _FUNCTION.match(line)
        if start is not None:
            caller = start.group(1)
            continue
        branch = _BRANCH.search(line)
        if branch is not None and branch.group(1) != caller:
            pairs.add((caller, branch.group(1)))
    return pairs


@pytest.fixture(scope="module", params=WAYS)
def image(request: pytest.FixtureRequest) -> tuple[str, Path, set[tuple[str, str]]]:
    path = elf(request.param)
    return request.param, path, calls(path)


def test_every_wrapper_calls_the_real_function(image: tuple[str, Path, set[tuple[str, str]]]) -> None:
    _, _, pairs = image
    callees = {callee for caller, callee in pairs}
    for name in WRAPPED:
        assert f"__wrap_{name}" in callees, f"nothing calls __wrap_{name}: the --wrap did not apply"
        assert (f"__wrap_{name}", f"__wrap_{name}") not in pairs
    for name in ("spiExchange", "digitalRead", "digitalWrite", "commanderSetSetpoint", *IMU_READS):
        assert (f"__wrap_{name}", name) in pairs, f"__wrap_{name} does not reach the real {name}"


def test_sensors_task_reads_the_wrapped_imu_and_the_self_tests_the_real_one(
        image: tuple[str, Path, set[tuple[str, str]]]) -> None:
    """The IMU from the plant (app/src/imu_wrap.c): sensorsTask's raw reads go through the
    wrappers; bmi088_perform_accel_selftest's reads stay inside bmi088_accel.c (a definition in the
    same object, which --wrap does not see) and bmi088_perform_gyro_selftest reads neither."""
    _, _, pairs = image
    for name in IMU_READS:
        assert ("sensorsTask", f"__wrap_{name}") in pairs
        assert ("sensorsTask", name) not in pairs
        assert not {("bmi088_perform_gyro_selftest", name),
                    ("bmi088_perform_gyro_selftest", f"__wrap_{name}")} & pairs
        real = {caller for caller, callee in pairs if callee == name}
        assert real <= {f"__wrap_{name}", "bmi088_perform_accel_selftest"}, sorted(real)
    assert ("bmi088_perform_accel_selftest", "bmi088_get_accel_data") in pairs
    assert ("bmi088_perform_accel_selftest", "__wrap_bmi088_get_accel_data") not in pairs


def test_imu_counts_use_the_firmwares_ranges() -> None:
    """imu_plant.h's counts per deg/s and per g are those of the ranges sensors_bmi088_bmp3xx.c
    configures (read in the tree the images were built from: the build's `source` link)."""
    tree = BUILD / WAYS[0] / "app" / "build" / "source"
    sensors = (tree / "src" / "hal" / "src" / "sensors_bmi088_bmp3xx.c").read_text()
    gyro_range = re.search(r"#define SENSORS_BMI088_GYRO_FS_CFG\s+BMI088_GYRO_RANGE_(\d+)_DPS", sensors)
    gyro_lsb = re.search(r"#define SENSORS_BMI088_DEG_PER_LSB_CFG\s+\(2\.0f \*(\d+)\.0f\) / 65536\.0f",
                         sensors)
    acc_range = re.search(r"#define SENSORS_BMI088_ACCEL_FS_CFG\s+BMI088_ACCEL_RANGE_(\d+)G", sensors)
    acc_lsb = re.search(r"#define SENSORS_BMI088_ACCEL_CFG\s+(\d+)", sensors)
    assert gyro_range and gyro_lsb and acc_range and acc_lsb
    assert gyro_range.group(1) == gyro_lsb.group(1) and acc_range.group(1) == acc_lsb.group(1)
    header = (ROOT / "firmware" / "crazyflie" / "app" / "src" / "imu_plant.h").read_text()
    gyro = re.search(r"#define IMU_PLANT_GYRO_LSB_PER_DPS \(65536\.0f / (\d+)\.0f\)", header)
    acc = re.search(r"#define IMU_PLANT_ACC_LSB_PER_G \(65536\.0f / (\d+)\.0f\)", header)
    assert gyro and acc
    assert int(gyro.group(1)) == 2 * int(gyro_range.group(1))
    assert int(acc.group(1)) == 2 * int(acc_range.group(1))


def test_locodeck_reaches_the_fake_dw1000(image: tuple[str, Path, set[tuple[str, str]]]) -> None:
    _, _, pairs = image
    assert {("spiRead", "__wrap_spiExchange"), ("spiWrite", "__wrap_spiExchange"),
            ("spiRead", "__wrap_digitalWrite"), ("uwbTask", "__wrap_digitalRead")} <= pairs
    assert not {("spiRead", "spiExchange"), ("spiWrite", "spiExchange"), ("uwbTask", "digitalRead")} & pairs


def test_no_motor_output_outside_motors_c(image: tuple[str, Path, set[tuple[str, str]]]) -> None:
    _, _, pairs = image
    real = {(caller, callee) for caller, callee in pairs if callee in MOTOR_ENTRIES}
    assert real <= MOTORS_C_INTERNAL, f"calls reaching a real motor entry: {sorted(real - MOTORS_C_INTERNAL)}"
    assert ("stabilizerTask", "__wrap_motorsSetRatio") in pairs


def test_log_groups_of_each_way(image: tuple[str, Path, set[tuple[str, str]]]) -> None:
    way, path, _ = image
    mapped = path.with_suffix(".map").read_text(errors="replace")
    assert ".log.hil" in mapped
    image_bytes = path.read_bytes()
    for name in ("plantStates", "plantRefused", "imuSynth", "imuReal", "sensStackFree"):
        assert f"{name}\0".encode() in image_bytes, f"hil.{name} is not in the {way} image"
    assert (".log.fc" in mapped) == (way == "core")
    assert (".param.fc" in mapped) == (way == "core")


def _sitl_names(kind: str) -> set[str]:
    source = (ROOT / "firmware" / "sitl" / "sitl_vars.c").read_text()
    rows = re.findall(r'(MEM|FUN|PAR)\("fc", "(\w+)"', source)
    return {name for macro, name in rows if (macro == "PAR") == (kind == "param")}


def test_fc_names_are_cf_sitls() -> None:
    glue = (ROOT / "firmware" / "crazyflie" / "app" / "src" / "glue_core.c").read_text()
    logs = set(re.findall(r"LOG_ADD(?:_BY_FUNCTION)?\(LOG_\w+, (\w+),", glue))
    params = set(re.findall(r"PARAM_ADD\(PARAM_\w+, (\w+),", glue))
    assert logs == _sitl_names("log")
    assert params == _sitl_names("param")


# --- the size budget ---------------------------------------------------------------------------

SIZE_A = """build/crazyflie/core/cf2.elf  :
section              size        addr
.isr_vector           392   134234112
.text              323688   134234512
.data                8852   536870912
.bss               102768   536879764
.ccmbss             64984   268435456
.ccmdata                0   268500440
.debug_info       1234567           0
Total             1735251
"""


def test_sections_are_counted_as_bitcrazes_size_py() -> None:
    figures = memories(parse_size_a(SIZE_A))
    assert figures == {"flash": 323688 + 8852, "ram": 8852 + 102768, "ccm": 64984}


def test_shipped_budget_loads_and_keeps_ccm_at_stock() -> None:
    budget = load_size_budget(BUDGET)
    assert set(budget.ways) == set(WAYS)
    for way in budget.ways.values():
        assert way.limits["ccm"] == budget.stock["ccm"]
        assert way.limits["ram"] > budget.stock["ram"]


def test_report_flags_a_figure_over_its_limit() -> None:
    budget: SizeBudget = load_size_budget(BUDGET)
    fine = dict(budget.ways["core"].limits)
    over = {**budget.ways["fork"].limits, "ccm": budget.stock["ccm"] + 8}
    lines, good = report(budget, {"core": fine, "fork": over})
    assert not good
    assert [line for line in lines if "OVER BUDGET" in line] == [
        line for line in lines if line.strip().startswith("fork  ccm")]
    assert f"CFAPP fork.ccm {budget.stock['ccm'] + 8}" in lines
    assert report(budget, {"core": fine})[1]


@pytest.mark.parametrize(("text", "field"), [
    ("", "stock"),
    ('[stock]\nflash = 1\nram = 1\nccm = 1\nsource = "s"\n[[way]]\nname = "core"\nflash = 1\nram = 1\n'
     'ccm = 1\nrationale = "r"\n', "way"),
    ('[stock]\nflash = 1\nram = 1\nccm = 1\nsource = "s"\n[[way]]\nname = "other"\nflash = 1\nram = 1\n'
     'ccm = 1\nrationale = "r"\n', "way[0].name"),
    ('way = []\n[stock]\nflash = -1\nram = 1\nccm = 1\nsource = "s"\n', "stock.flash"),
])
def test_budget_errors_name_the_field(tmp_path: Path, text: str, field: str) -> None:
    path = tmp_path / "size.toml"
    path.write_text(text)
    with pytest.raises(FixtureError) as caught:
        load_size_budget(path)
    assert caught.value.field == field


def test_the_build_checks_its_size_budget() -> None:
    """make cf-app-size is what make test runs: both ways within the budget."""
    command = [str(ROOT / ".venv" / "bin" / "python"), "-m", "hil.crazyflie.size", str(BUDGET),
               *(f"{way}={elf(way)}" for way in WAYS)]
    done = subprocess.run(command, capture_output=True, text=True, check=False, cwd=ROOT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert sum(line.startswith("CFAPP ") for line in done.stdout.splitlines()) == 6


# --- flashing (a fake of cflib's bootloader; no radio) -----------------------------------------

class FakeBootloader:
    made: ClassVar[list[FakeBootloader]] = []

    def __init__(self, uri: str, fail: Exception | None = None) -> None:
        self.uri = uri
        self.fail = fail
        self.flashed: list[tuple[str, bool, list[Target]]] = []
        FakeBootloader.made.append(self)

    def flash_full(self, cf: None, filename: str, warm: bool, targets: list[Target],
                   progress_cb: Callable[[str, int], None]) -> None:
        assert cf is None
        if self.fail is not None:
            raise self.fail
        progress_cb("Writing", 100)
        self.flashed.append((filename, warm, targets))


URI = "radio://0/80/2M/E7E7E7E7E7"


def radios(*serials: str) -> Callable[[], Sequence[str]]:
    return lambda: serials


@pytest.fixture
def binary(tmp_path: Path) -> Path:
    path = tmp_path / "cf2.bin"
    path.write_bytes(b"\x00" * 16)
    return path


def test_flash_warm_boots_and_writes_the_stm32(binary: Path) -> None:
    FakeBootloader.made.clear()
    progress: list[tuple[str, int]] = []
    cf_flash.flash(URI, binary, bootloader=FakeBootloader, radios=radios("serial0"),
                   progress=lambda m, p: progress.append((m, p)))
    (made,) = FakeBootloader.made
    assert made.uri == URI
    assert made.flashed == [(str(binary), True, [cf_flash.STM32_FIRMWARE])]
    assert Target("cf2", "stm32", "fw", [], []) == cf_flash.STM32_FIRMWARE
    assert progress == [("Writing", 100)]


def test_flash_without_a_crazyradio_says_so(binary: Path) -> None:
    FakeBootloader.made.clear()
    with pytest.raises(cf_flash.FlashError, match="no Crazyradio is attached"):
        cf_flash.flash(URI, binary, bootloader=FakeBootloader, radios=radios())
    assert FakeBootloader.made == []


def test_flash_when_usb_cannot_be_searched(binary: Path) -> None:
    def broken() -> Sequence[str]:
        raise OSError("No backend available")

    with pytest.raises(cf_flash.FlashError, match="cannot look for a Crazyradio on USB: No backend"):
        cf_flash.flash(URI, binary, bootloader=FakeBootloader, radios=broken)


@pytest.mark.parametrize(("uri", "message"), [
    ("sitl", "is a sitl DUT; flashing needs a Crazyradio URI"),
    ("usb://0", "is a usb DUT"),
    ("tcp://x", "is not a kind of DUT"),
])
def test_flash_refuses_other_duts(binary: Path, uri: str, message: str) -> None:
    with pytest.raises(cf_flash.FlashError, match=re.escape(message)):
        cf_flash.flash(uri, binary, bootloader=FakeBootloader, radios=radios("serial0"))


def test_flash_needs_the_image(tmp_path: Path) -> None:
    with pytest.raises(cf_flash.FlashError, match="make cf-app"):
        cf_flash.flash(URI, tmp_path / "missing.bin", bootloader=FakeBootloader, radios=radios("serial0"))


def test_flash_reports_a_bootloader_failure(binary: Path) -> None:
    def failing(uri: str) -> FakeBootloader:
        return FakeBootloader(uri, Exception("Could not connect to bootloader"))

    with pytest.raises(cf_flash.FlashError, match="failed: Could not connect to bootloader"):
        cf_flash.flash(URI, binary, bootloader=failing, radios=radios("serial0"))


def test_flash_main_exit_status(binary: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cf_flash.main(["sitl", str(binary)]) == 1
    assert "flashing needs a Crazyradio URI" in capsys.readouterr().err
    assert cf_flash.main([]) == 2
