# SPDX-License-Identifier: GPL-3.0-or-later
"""The DUT interface every live adapter implements (:class:`Dut`) and what describes a kind of DUT
(:class:`DutKind`); the kinds themselves are the table of :mod:`hil.dut.registry`.

A DUT is named by a spec string (``sitl``, a cflib URI, ``replay:<file.mcap>``, ``none``); the
registry resolves it to its kind. A kind's *features* say what it can do, so that tests needing
something the chosen DUT lacks are skipped with that reason instead of failing or vanishing:

- ``live``: firmware runs; scenarios can be run through it.
- ``lockstep``: virtual time (ADVANCE frames): SITL only.
- ``sitl``: the bench owns the cf-sitl process (it can kill it: fault tests).
- ``hardware``: a real Crazyflie.
- ``replay``: a recording; nothing runs, the budgets re-judge what was recorded.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Protocol, Self

from emulator.scenario import Scenario
from hil.link import frames as lf
from hil.link.capacity import Link
from hil.link.port import FrameLink

FEATURES = ("live", "lockstep", "sitl", "hardware", "replay")

LogCallback = Callable[[str, int, Mapping[str, float]], None]
"""(block name, DUT timestamp ms, {"group.name": value})."""
LogBlocks = Mapping[str, tuple[int, tuple[str, ...]]]
"""Log blocks by name: (period ms, variables)."""


class ClosedOnExit:
    """``with`` brings the object up (:meth:`bring_up`) and closes it on the way out, and also when
    bringing it up failed half way, so that nothing it started is left behind. :meth:`close` must
    be idempotent and cope with a half-started object."""

    def bring_up(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        try:
            self.bring_up()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


@dataclass(frozen=True)
class DutInfo:
    """What a DUT is (provenance) and what it can do."""

    kind: str
    """Provenance ``dut``: ``sitl``, ``udp`` (a SITL the bench did not start), ``crazyflie``, ``replay``."""
    uri: str
    firmware: str
    """Build id of cf-sitl, the Crazyflie's firmware revision, or the recording's firmware."""
    features: frozenset[str]


@dataclass(frozen=True)
class DutSetup:
    """What a live DUT is opened with: the radio id of the scenario's DUT agent (cf-sitl takes it
    on its command line), the run's seed, cflib's TOC cache directory, and the cf-sitl binary the
    ``sitl`` kind runs (None: the bench's own build, made if needed; ``--sitl-binary``)."""

    radio_id: int
    seed: int
    cache_dir: Path
    sitl_binary: Path | None = None


class Session(Protocol):
    """What configuring a DUT needs of the scheduler that will drive it (HELLO and the table go
    through it, so that it knows the DUT's time 0 and where its link frames start)."""

    def start(self) -> lf.HelloAck: ...

    def table(self, blob: bytes) -> lf.TableResult: ...


@dataclass
class Configuration:
    """What configuring a DUT did: the params written (in order) and what it could not do."""

    params: list[tuple[str, float]]
    notes: list[str] = field(default_factory=list)
    """One line per log variable the DUT lacks (budgets needing it come out INCONCLUSIVE)."""


class Dut(Protocol):
    """A live DUT, as the runner and the schedulers use it. Entering the context starts and
    connects it; leaving closes it (idempotent)."""

    def __enter__(self) -> Self: ...

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None: ...

    @property
    def info(self) -> DutInfo: ...

    @property
    def link(self) -> FrameLink:
        """Link frames to and from the DUT (``firmware/LINK_FRAMES.md``)."""
        ...

    def close(self) -> None: ...

    def alive(self) -> str | None:
        """None while the DUT can answer; otherwise why it cannot."""
        ...

    def set_param(self, name: str, value: float) -> None:
        """Write a param and wait until the DUT confirms it."""
        ...

    def configure(self, session: Session, scenario: Scenario, table: bytes, blocks: LogBlocks,
                  on_log: LogCallback) -> Configuration:
        """Make the DUT ready for ``scenario``: HELLO, formation table, params, log blocks."""
        ...


@dataclass(frozen=True)
class DutKind:
    """One kind of DUT: how a spec names it, what it can do, what recordings call it."""

    name: str
    spec: str
    """The spec itself (``sitl``, ``none``) or, ending in ``:`` or ``://``, the prefix of its specs
    (matched by :func:`hil.dut.registry.resolve` alone)."""
    provenance: str
    """The recordings' provenance ``dut`` of a run on this kind."""
    features: frozenset[str]
    summary: str
    """``<how a spec looks>: <what it is>``, its line in the list of kinds."""


@dataclass(frozen=True)
class LiveKind(DutKind):
    """A kind whose firmware runs: it has a link and a factory of (not yet started) DUTs."""

    link: Link
    factory: Callable[[LiveKind, str, DutSetup], Dut]

    def open(self, spec: str, setup: DutSetup) -> Dut:
        """The DUT of ``spec`` (enter it to start and connect)."""
        return self.factory(self, spec, setup)


class DutError(RuntimeError):
    """A DUT could not be started, connected or configured (the message says which and why)."""


class DutLinkLostError(RuntimeError):
    """The DUT stopped answering mid-run. ``t_s`` is the bench time of the last completed window."""

    def __init__(self, t_s: float, reason: str) -> None:
        super().__init__(f"DUT link lost at t = {t_s:.3f} s: {reason}")
        self.t_s = t_s
        self.reason = reason


__all__ = [
    "FEATURES",
    "Configuration",
    "Dut",
    "DutError",
    "DutInfo",
    "DutKind",
    "DutLinkLostError",
    "DutSetup",
    "LiveKind",
    "LogBlocks",
    "LogCallback",
    "Session",
]
