# SPDX-License-Identifier: GPL-3.0-or-later
"""Every example in the cflib 0.1.34 wheel's ``examples/`` directory that needs no hardware deck,
run unmodified against a fresh ``hil sitl`` (cf-sitl in real time behind the bench's CRTP proxy,
with the emulated world and plant: :mod:`hil.standalone`, docs/crtp_cflib.md §10), the URI given
the way each example takes it (``uri_helper.uri_from_env``: ``$CFLIB_URI``), each with a bounded
timeout and exit status 0.

The motion examples must move the DUT's body, as the bench sees it: its path length
(``Standalone.path_m``) and the height it reached, with every flight packet understood by the
bench's commander (Bitcraze's planner for the high-level ones).

The motion examples also run against cf-sitl alone, where they move its own standalone body
(:func:`test_motion_example_moves_cf_sitls_own_body`), but for the two that wait on cflib's
reset_estimator: nothing positions cf-sitl alone.

Cost: the short examples run in ``make test`` (about 30 s in all). The motion examples sleep
through their flight plans and run only with ``CFLIB_EXAMPLES_LONG=1`` in the environment (a long
target's switch, like ``SOAK_SECONDS``): a few minutes together (docs/crtp_cflib.md §11).
``logging/basiclog_sync.py`` is run and checked sample by sample in test_sitl_cflib_example.py.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import cflib
import pytest

from hil.standalone.run import Standalone

from .conftest import LogCollector, Sitl, connected

EXAMPLES = Path(cflib.__file__).resolve().parent.parent / "examples"
LONG = os.environ.get("CFLIB_EXAMPLES_LONG") == "1"


@dataclass(frozen=True)
class Example:
    path: str
    timeout_s: float
    says: str            # a line part the example prints when it did its job
    flies_m: float = 0.0  # the least path length the body must have flown (motion examples)
    rises_m: float = 0.0  # the least height the body must have reached (motion examples)
    long: bool = False
    positioned: bool = False  # waits on cflib's reset_estimator: needs a positioning system (hil sitl)


RUN = [
    Example("logging/basiclog.py", 60, "pm.vbat: 3.699"),  # 3.7 V fetched as FP16 (3.69922)
    Example("parameters/basicparam.py", 60, "Read back: pid_attitude.pitch_kd=0.1234"),
    # cf-sitl has no persistent parameter storage: the example's "none" path, exit 0
    Example("parameters/persistent_params.py", 60, "No persistent parameters"),
    Example("step-by-step/sbs_connect_log_param.py", 60, "stabilizer.estimator set at number: 1"),
    # forward/back 0.8 m each, up/down 0.5 m each, right/left 0.5 m each, half a circle of r 0.5 m,
    # 1.1 m of move_distance, 0.5 m of start_left, the take-off and landing: well over 5 m
    Example("autonomy/motion_commander_demo.py", 120, "Doing other work", flies_m=5.0, rises_m=0.25,
            long=True),
    # takeoff to 1 m, the figure 8 (relative), landing: over 5 m
    Example("autonomy/autonomous_sequence_high_level.py", 120, "The sequence is 7.3 seconds long",
            flies_m=5.0, rises_m=0.9, long=True, positioned=True),
    # take-off to 0.4 m, then a 1 m square at 1.2 m: over 6 m
    Example("autonomy/autonomous_sequence.py", 180, "Setting position (0.0, 0.0, 0.0, 0)", flies_m=6.0,
            rises_m=1.1, long=True, positioned=True),
]

SKIP = {
    "logging/basiclog_sync.py": "run and checked sample by sample in test_sitl_cflib_example.py",
    "parameters/persistent_params_from_file.py":
        "writes and persists the Active Marker deck's activeMarker.* params (a deck, persistent storage)",
    "step-by-step/sbs_motion_commander.py": "waits for a Flow deck (deck.bcFlow2) and exits 1 without one",
    "step-by-step/sbs_swarm.py":
        "four hard-coded radio:// URIs (no CFLIB_URI) and the LED ring's led.bitmask param",
    "lighthouse/multi_bs_geometry_estimation.py": "a Lighthouse deck and base stations",
    "lighthouse/upload_geos.py": "a Lighthouse deck, a hard-coded radio:// URI and geometry file path",
}


def test_every_example_is_run_or_skipped_with_a_reason() -> None:
    found = {str(p.relative_to(EXAMPLES)) for p in EXAMPLES.rglob("*.py")}
    assert found, f"the cflib wheel's examples are missing under {EXAMPLES}"
    listed = {e.path for e in RUN} | set(SKIP)
    assert found == listed
    assert not {e.path for e in RUN} & set(SKIP)


def run_example(example: Example, uri: str, cwd: Path) -> None:
    """Runs ``example`` unmodified against ``uri``: exit 0, its line printed, no traceback."""
    env = {**os.environ, "CFLIB_URI": uri}
    done = subprocess.run([sys.executable, str(EXAMPLES / example.path)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=example.timeout_s, check=False)
    output = done.stdout + done.stderr
    assert done.returncode == 0, output[-3000:]
    assert example.says in done.stdout, output[-3000:]
    assert "Traceback" not in output, output[-3000:]


@pytest.mark.parametrize("example", RUN, ids=lambda e: e.path)
def test_example_runs_unmodified(example: Example, hil_sitl: Standalone, tmp_path: Path) -> None:
    if example.long and not LONG:
        pytest.skip("sleeps through a flight plan: runs with CFLIB_EXAMPLES_LONG=1")
    run_example(example, hil_sitl.uri, tmp_path)
    if example.flies_m > 0:
        commander = hil_sitl.commander
        assert commander.commands > 0 and commander.refused == 0, (commander.commands, commander.refused)
        assert hil_sitl.path_m >= example.flies_m, hil_sitl.path_m
        assert hil_sitl.top_m >= example.rises_m, hil_sitl.top_m
        assert hil_sitl.position()[2] < 0.1, hil_sitl.position()  # it landed


def body_flown(uri: str, cache: Path) -> dict[str, float]:
    """cf-sitl's standalone body's path length and command counts, read by a client of its own."""
    with connected(uri, cache) as scf:
        names = ["sitl.bodyDist", "sitl.bodyCmds", "sitl.bodyRefused", "sitl.memWrites"]
        log = LogCollector(scf.cf, "body", 10, names)
        log.start()
        _, data = log.wait_samples(1)[-1]
        log.stop()
    return {name: float(value) for name, value in data.items()}


@pytest.mark.parametrize("example", [e for e in RUN if e.flies_m > 0 and not e.positioned],
                         ids=lambda e: e.path)
def test_motion_example_moves_cf_sitls_own_body(example: Example, sitl: Sitl, tmp_path: Path) -> None:
    """cf-sitl alone (no bench): the motion examples move its standalone body (firmware/sitl/commander.h);
    after the example has gone, a second client reads ``sitl.bodyDist`` (the path length the body
    flew; it keeps its state when its client leaves) and ``sitl.bodyCmds``. Bitcraze's Kalman filter,
    fed nothing here, does not settle, as on a Crazyflie without a positioning system: the examples
    that wait on cflib's reset_estimator (``positioned``) run against ``hil sitl`` only."""
    if not LONG:
        pytest.skip("sleeps through a flight plan: runs with CFLIB_EXAMPLES_LONG=1")
    run_example(example, sitl.uri, tmp_path)
    body = body_flown(sitl.uri, tmp_path / "probe-cache")
    assert body["sitl.bodyCmds"] > 0, body
    assert body["sitl.bodyRefused"] == 0, body
    assert body["sitl.bodyDist"] >= example.flies_m, body
