# SPDX-License-Identifier: GPL-3.0-or-later
"""The table of DUT kinds: every spec form resolves to its kind with its features and link; an
unknown spec is refused with the list of kinds; only live kinds open a DUT; `hil run --dut none`
and `hil replay` go through the kinds that run no firmware."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil import cli
from hil.dut.base import FEATURES, DutError, LiveKind
from hil.dut.registry import KINDS, NONE, REPLAY, SITL, live_kind, replay_path, resolve
from hil.dut.world_only import NOTE
from hil.recording import Recording


@pytest.mark.parametrize(("spec", "name", "provenance", "features", "link"), [
    ("sitl", "sitl", "sitl", {"live", "lockstep", "sitl"}, "udp"),
    ("udp://127.0.0.1:19850", "udp", "udp", {"live", "lockstep"}, "udp"),
    ("radio://0/80/2M/E7E7E7E726", "radio", "crazyflie", {"live", "hardware"}, "radio"),
    ("usb://0", "usb", "crazyflie", {"live", "hardware"}, "usb"),
    ("serial:///dev/ttyUSB0", "serial", "crazyflie", {"live", "hardware"}, "serial"),
])
def test_live_specs_resolve_to_their_kind_features_and_link(spec: str, name: str, provenance: str,
                                                              features: set[str], link: str) -> None:
    kind = live_kind(spec)
    assert (kind.name, kind.provenance, set(kind.features), kind.link.name) == (name, provenance, features,
                                                                                 link)
    assert resolve(spec) is kind


def test_replay_and_none_resolve_but_run_no_firmware() -> None:
    assert resolve("replay:recordings/afc_converge.mcap") is REPLAY
    assert replay_path("replay:recordings/afc_converge.mcap") == Path("recordings/afc_converge.mcap")
    assert replay_path("sitl") is None
    assert resolve("none") is NONE and not NONE.features
    for spec in ("replay:x.mcap", "none"):
        with pytest.raises(DutError, match="runs no firmware"):
            live_kind(spec)
    with pytest.raises(DutError, match=r"is not replay:<file\.mcap>"):
        replay_path("replay:")


def test_an_unknown_spec_lists_every_kind() -> None:
    with pytest.raises(DutError) as caught:
        resolve("tcp://1.2.3.4")
    message = str(caught.value)
    assert message.startswith("dut: 'tcp://1.2.3.4' is not a kind of DUT; the kinds are:")
    assert [line.strip() for line in message.splitlines()[1:]] == [kind.summary for kind in KINDS]
    with pytest.raises(DutError):
        resolve("sitl2")  # a named kind matches exactly


def test_every_kind_has_a_unique_spec_and_known_features() -> None:
    assert len({kind.spec for kind in KINDS}) == len(KINDS)
    for kind in KINDS:
        assert kind.features <= set(FEATURES)
        assert ("live" in kind.features) == isinstance(kind, LiveKind)
        assert kind.summary.startswith(kind.spec)  # the list of kinds shows how a spec looks
    assert SITL in KINDS


def test_hil_run_with_dut_none_runs_the_world_alone_records_it_and_judges_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    records = tmp_path / "records"
    assert cli.main(["run", "rates_p2p_vs_hybrid", "--variant", "n1_hybrid", "--dut", "none",
                     "--record-dir", str(records)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("DUT: none. The emulated world (anchors, neighbours, channel) runs alone")
    path = records / "rates_p2p_vs_hybrid_n1_hybrid.mcap"
    assert "rates_p2p_vs_hybrid/n1_hybrid: 10 s of virtual time" in out and f"recorded to {path}" in out
    recording = Recording.open(path)
    assert recording.provenance["dut"] == NONE.provenance == "none"
    assert (recording.provenance["scenario"], recording.provenance["variant"]) == ("rates_p2p_vs_hybrid",
                                                                                    "n1_hybrid")
    t, xyz = recording.truth("0x33")  # the DUT's receiver, at its start, at 100 Hz for the whole run
    assert len(t) == 1001 and t[-1] == pytest.approx(10.0)
    assert {tuple(p) for p in xyz.tolist()} == {(0.0, 0.0, 1.5)}
    frames = list(recording.injected())
    received = int(out.split("TDoA3 ")[1].split(",")[0])
    assert len(frames) == received > 0 and {f.receiver for f in frames} == {"0x33"}
    bench = [e.message for e in recording.events() if e.name == "bench"]
    assert bench == [NOTE, "run completed (10 of 10 s)"]
    assert recording.budgets() == []
    assert recording.attachment("scenario.toml").decode().startswith("# SPDX-License-Identifier")


def test_hil_replay_judges_a_recording_through_the_replay_dut(capsys: pytest.CaptureFixture[str]) -> None:
    recording = Path(__file__).resolve().parents[2] / "recordings" / "afc_converge.mcap"
    assert cli.main(["replay", str(recording)]) == 0
    assert "afc_converge.convergence_time" in capsys.readouterr().out


def test_hil_run_with_dut_none_never_replaces_a_finished_recording_without_overwrite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["run", "rates_p2p_vs_hybrid", "--variant", "n1_hybrid", "--dut", "none", "--record-dir",
            str(tmp_path)]
    assert cli.main(args) == 0
    path = tmp_path / "rates_p2p_vs_hybrid_n1_hybrid.mcap"
    first = path.read_bytes()
    capsys.readouterr()
    assert cli.main(args) == 2
    assert "pass --overwrite to replace it" in capsys.readouterr().err
    assert path.read_bytes() == first
    assert cli.main([*args, "--overwrite"]) == 0
    assert Recording.open(path).provenance["dut"] == "none"
