# SPDX-License-Identifier: GPL-3.0-or-later
"""Fixtures for the cf-sitl tests: build the binary, start it, connect the real cflib.

cf-sitl is started with ``--port 0`` (the kernel picks a free port) and prints
``cf-sitl ready udp://127.0.0.1:<port> radio-id 0x<id>`` once its socket is bound; the fixture
waits for that line (select on its stdout, bounded) instead of sleeping, and stops the process by
its handle. cflib's ``open_link`` has no timeout of its own, so connecting runs in a thread that
the fixture joins with one.
"""

from __future__ import annotations

import re
import selectors
import shutil
import subprocess
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import cflib.crtp
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

from emulator.flight import PlantKind
from hil.link.cflib_transport import AppLink

REPO = Path(__file__).resolve().parents[2]
BINARY = REPO / "build" / "fw" / "sitl" / "cf-sitl"
READY = re.compile(r"^cf-sitl ready (udp://127\.0\.0\.1:(\d+)) radio-id 0x([0-9a-f]{2})$")
TIMEOUT_S = 20.0


@pytest.fixture(scope="session")
def sitl_binary() -> Path:
    if shutil.which("make") is None or shutil.which("gcc") is None:
        pytest.skip("make or gcc is not installed: cf-sitl cannot be built")
    done = subprocess.run(["make", "-s", "build/fw/sitl/cf-sitl"], cwd=REPO, capture_output=True, text=True,
                          check=False)
    if done.returncode != 0:
        pytest.fail(f"building cf-sitl failed:\n{done.stdout}\n{done.stderr}")
    return BINARY


@dataclass
class Sitl:
    process: subprocess.Popen[str]
    uri: str
    port: int
    radio_id: int


@contextmanager
def running_sitl(binary: Path, *args: str) -> Iterator[Sitl]:
    """Starts cf-sitl on a free port and yields once it is ready; stops it afterwards."""
    proc = subprocess.Popen([str(binary), "--port", "0", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        with selectors.DefaultSelector() as sel:
            sel.register(proc.stdout, selectors.EVENT_READ)
            if not sel.select(TIMEOUT_S):
                pytest.fail(f"cf-sitl printed no readiness line within {TIMEOUT_S} s")
        line = proc.stdout.readline().strip()
        m = READY.match(line)
        if m is None:
            err = proc.stderr.read() if proc.poll() is not None and proc.stderr else ""
            pytest.fail(f"unexpected cf-sitl output {line!r} {err}")
        yield Sitl(proc, m.group(1), int(m.group(2)), int(m.group(3), 16))
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def hil_sitl(sitl_binary: Path, request: pytest.FixtureRequest) -> Iterator[Any]:
    """``hil sitl`` (:class:`hil.standalone.run.Standalone`) on a free port, the default scenario's
    world, its loop in a thread; the flying plant unless parametrized indirectly with "ideal"."""
    # Imported here: hil.standalone needs Bitcraze's bindings (make cffirmware); the other tests do not.
    from hil.standalone.run import Standalone, StandaloneOptions  # noqa: PLC0415

    plant = cast(PlantKind, getattr(request, "param", "flying"))
    with Standalone(StandaloneOptions(port=0, sitl_binary=sitl_binary, plant=plant)) as standalone:
        loop = threading.Thread(target=standalone.run, name="hil sitl", daemon=True)
        loop.start()
        try:
            yield standalone
        finally:
            standalone.stop()
            loop.join(timeout=10.0)


@pytest.fixture
def sitl(sitl_binary: Path) -> Iterator[Sitl]:
    with running_sitl(sitl_binary) as s:
        yield s


@contextmanager
def connected(uri: str, cache: Path) -> Iterator[SyncCrazyflie]:
    """SyncCrazyflie opened through ``fully_connected`` (every param read), bounded in time."""
    cflib.crtp.init_drivers()
    scf = SyncCrazyflie(uri, cf=Crazyflie(rw_cache=str(cache)))
    failure: list[BaseException] = []

    def connect() -> None:
        try:
            scf.open_link()
            scf.wait_for_params()
        except BaseException as exc:  # reported by the joining thread
            failure.append(exc)

    t = threading.Thread(target=connect, daemon=True)
    t.start()
    t.join(TIMEOUT_S)
    if t.is_alive():
        pytest.fail(f"cflib did not reach fully_connected on {uri} within {TIMEOUT_S} s")
    if failure:
        raise failure[0]
    try:
        yield scf
    finally:
        scf.close_link()


@pytest.fixture
def scf(sitl: Sitl, tmp_path: Path) -> Iterator[SyncCrazyflie]:
    with connected(sitl.uri, tmp_path / "cache") as s:
        yield s


@pytest.fixture
def link(scf: SyncCrazyflie) -> Iterator[AppLink]:
    app = AppLink(scf.cf)
    yield app
    app.close()


class Updates:
    """Values cflib reports for one param, in order."""

    def __init__(self, cf: Any, name: str) -> None:
        self.values: list[str] = []
        self._cond = threading.Condition()
        group, short = name.split(".")
        cf.param.add_update_callback(group=group, name=short, cb=self._cb)

    def _cb(self, _name: str, value: str) -> None:
        with self._cond:
            self.values.append(value)
            self._cond.notify_all()

    def wait(self, value: str) -> list[str]:
        with self._cond:
            assert self._cond.wait_for(lambda: value in self.values, TIMEOUT_S), self.values
            return list(self.values)


def set_param(cf: Any, name: str, value: float) -> None:
    """Writes a param and waits for the drone's echo (so later packets see the new value)."""
    updates = Updates(cf, name)
    cf.param.set_value(name, value)
    updates.wait(str(value))


@dataclass
class LogCollector:
    """A cflib log block and the samples it delivered: (timestamp ms, {name: value})."""

    cf: Any
    name: str
    period_ms: int
    variables: list[str]
    samples: list[tuple[int, dict[str, Any]]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._lock = threading.Lock()
        self._started = threading.Event()
        self._enough = threading.Event()
        self._wanted = 0
        self.config = LogConfig(name=self.name, period_in_ms=self.period_ms)
        for v in self.variables:
            self.config.add_variable(v)
        self.config.data_received_cb.add_callback(self._on_data)
        self.config.started_cb.add_callback(self._on_started)

    def _on_data(self, timestamp: int, data: dict[str, Any], _conf: LogConfig) -> None:
        with self._lock:
            self.samples.append((timestamp, dict(data)))
            if self._wanted and len(self.samples) >= self._wanted:
                self._enough.set()

    def _on_started(self, _conf: LogConfig, started: bool) -> None:
        if started:
            self._started.set()

    def start(self) -> None:
        self.cf.log.add_config(self.config)
        self.config.start()
        assert self._started.wait(TIMEOUT_S), "the log block did not start"

    def wait_samples(self, n: int) -> list[tuple[int, dict[str, Any]]]:
        with self._lock:
            self._wanted = n
            if len(self.samples) >= n:
                self._enough.set()
        assert self._enough.wait(TIMEOUT_S), f"{n} log samples did not arrive in {TIMEOUT_S} s"
        return self.snapshot()

    def snapshot(self) -> list[tuple[int, dict[str, Any]]]:
        with self._lock:
            return list(self.samples)

    def stop(self) -> None:
        self.config.stop()
