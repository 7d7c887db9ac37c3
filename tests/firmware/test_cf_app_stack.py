# SPDX-License-Identifier: GPL-3.0-or-later
"""The app task's static stack bound (hil/crazyflie/stack.py, make cf-app-stack).

Synthetic call graphs (.ci text as GCC 12's -fcallgraph-info=su writes it, objdump and nm text)
show the check fails on a too-deep path and names it, reports a recursion, an unresolved indirect
call and an unbounded frame, follows --wrap as the final link does and reads library frames from the
disassembly. Against the two cf2 builds (`make cf-app`, which make test runs before pytest): both
ways hold their limits (the app task; the sensors and Loco deck tasks the app's wrappers run on)
without a gap, and the indirect-call targets and bounded buffers the budget names still have the
callers it says.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pytest

from emulator.errors import FixtureError
from hil.crazyflie import stack as cs

ROOT = Path(__file__).resolve().parents[2]
BUDGET = ROOT / "fixtures" / "budgets" / "crazyflie" / "size.toml"
BUILD = ROOT / "build" / "crazyflie"
WRAPS = ("spiExchange", "digitalRead", "digitalWrite", "commanderSetSetpoint",
         "motorsSetRatio", "motorsBeep", "motorsTest", "motorsStop",
         "bmi088_get_gyro_data", "bmi088_get_accel_data")
CONFIG = "CONFIG_APP_STACKSIZE=200\n"


def ci(unit: str, functions: Sequence[tuple[str, int] | tuple[str, int, str]],
       calls: Sequence[tuple[str, str]]) -> str:
    """A .ci file: (name, frame[, qualifier]) defined in ``unit`` (a name with "static:" prefix is
    file-local), calls as (source, target) names (a target may be external or __indirect_call)."""
    def title(name: str) -> str:
        return f"/src/{unit}:{name.removeprefix('static:')}" if name.startswith("static:") else name
    local = {f[0].removeprefix("static:"): title(f[0]) for f in functions}
    lines = [f'graph: {{ title: "/src/{unit}"']
    for f in functions:
        qualifier = f[2] if len(f) == 3 else "static"
        name = f[0].removeprefix("static:")
        lines.append(f'node: {{ title: "{title(f[0])}" label: "{name}\\n/src/{unit}:1:1\\n{f[1]} bytes '
                     f'({qualifier})" }}')
    for caller, callee in calls:
        source, target = caller.removeprefix("static:"), callee.removeprefix("static:")
        if target not in local:
            lines.append(f'node: {{ title: "{target}" label: "{target}\\n/inc/x.h:1:1" shape : ellipse }}')
        site = f' label: "/src/{unit}:7:3"' if target == cs.INDIRECT else ""
        lines.append(f'edge: {{ sourcename: "{local[source]}" targetname: "{local.get(target, target)}"'
                     f'{site} }}')
    return "\n".join(lines) + "\n}\n"


def budget(limit_words: int = 200, margin: float = 0.0, context: int = 8,
           indirect: Sequence[cs.Indirect] = (), cuts: Sequence[str] = ()) -> cs.StackBudget:
    task = cs.Task("app", "task.c:entry", None, limit_words, margin, "synthetic")
    return cs.StackBudget(context, "synthetic context", [task], {i.function: i for i in indirect},
                          {cut: "synthetic" for cut in cuts})


def way(*units: str, disassembly: str = "", symbols: str = "", wraps: Sequence[str] = ()) -> cs.Way:
    return cs.Way(cs.build_graph([cs.parse_ci(u) for u in units], wraps),
                  cs.parse_disassembly(disassembly, symbols), CONFIG)


CHAIN = ci("task.c", [("static:entry", 16), ("middle", 100), ("deep", 300), ("shallow", 20)],
           [("static:entry", "middle"), ("static:entry", "shallow"), ("middle", "deep")])


def test_the_deepest_path_sums_its_frames_and_adds_the_context() -> None:
    lines, good = cs.report(budget(), {"core": way(CHAIN)})
    assert good
    assert lines[1].startswith("  core  app: 424 B = 416 B deepest path + 8 B context; stack 800 B")
    assert "deepest path: task.c:entry 16 > middle 100 > deep 300" in lines[2]


def test_a_too_deep_path_fails_and_names_the_path() -> None:
    lines, good = cs.report(budget(limit_words=100), {"core": way(CHAIN)})
    assert not good
    assert "OVER BUDGET" in lines[1]
    assert lines[-1] == ("cf-app stack: core app: 424 B over its limit of 400 B along "
                         "task.c:entry > middle > deep")


def test_the_margin_lowers_the_limit() -> None:
    _, good = cs.report(budget(limit_words=120, margin=0.0), {"core": way(CHAIN)})
    assert good
    lines, good = cs.report(budget(limit_words=120, margin=0.25), {"core": way(CHAIN)})
    assert not good and "limit 360 B (25% margin)" in lines[1]


def test_a_recursion_is_a_gap_even_within_the_limit() -> None:
    unit = ci("task.c", [("static:entry", 8), ("a", 8), ("b", 8)],
              [("static:entry", "a"), ("a", "b"), ("b", "a")])
    lines, good = cs.report(budget(limit_words=1000), {"fork": way(unit)})
    assert not good
    assert "    gap: recursion: a > b > a" in lines
    assert "GAP" in lines[1] and "gap(s)" in lines[-1]


def test_a_cut_function_is_counted_once_and_other_recursion_still_fails() -> None:
    unit = ci("task.c", [("static:entry", 8), ("assertFail", 40), ("print", 16), ("lock", 4)],
              [("static:entry", "lock"), ("lock", "assertFail"), ("assertFail", "print"), ("print", "lock")])
    result = cs.bound(way(unit).functions, {}, "task.c:entry", {}, cuts=["assertFail"])
    # entry > lock > assertFail > print > lock (whose call back into assertFail is not followed)
    assert result.depth == 8 + 4 + 40 + 16 + 4
    assert result.gaps == ()
    assert any("assertFail: the calls back into it" in note and "lock" in note for note in result.notes)
    assert cs.bound(way(unit).functions, {}, "task.c:entry", {}).gaps != ()


def test_an_unresolved_indirect_call_is_a_gap_and_the_budget_resolves_it() -> None:
    unit = ci("task.c", [("static:entry", 8), ("static:callback", 200), ("dispatch", 16)],
              [("static:entry", "dispatch"), ("dispatch", cs.INDIRECT), ("static:entry", "static:callback")])
    result = cs.bound(way(unit).functions, {}, "task.c:entry", {})
    assert result.gaps == ("dispatch: indirect call (task.c:7:3) with no targets or bound in "
                           "[[stack.indirect]]",)
    named = cs.Indirect("dispatch", ("task.c:callback",), None, "synthetic")
    result = cs.bound(way(unit).functions, {}, "task.c:entry", {"dispatch": named})
    assert result.gaps == () and result.depth == 8 + 16 + 200
    bounded = cs.Indirect("dispatch", (), 500, "synthetic")
    result = cs.bound(way(unit).functions, {}, "task.c:entry", {"dispatch": bounded})
    assert result.gaps == () and result.depth == 8 + 16 + 500
    missing = cs.Indirect("dispatch", ("nowhere",), None, "synthetic")
    gaps = cs.bound(way(unit).functions, {}, "task.c:entry", {"dispatch": missing}).gaps
    assert "is not in the image" in gaps[0]


def test_an_unbounded_dynamic_frame_is_a_gap_unless_the_budget_bounds_it() -> None:
    unit = ci("task.c", [("static:entry", 8), ("vla", 24, "dynamic"), ("alloca", 32, "dynamic,bounded")],
              [("static:entry", "vla"), ("static:entry", "alloca")])
    result = cs.bound(way(unit).functions, {}, "task.c:entry", {})
    assert len(result.gaps) == 1 and "vla" in result.gaps[0] and "cannot bound" in result.gaps[0]
    assert any("alloca: dynamic frame, bounded by GCC at 32 B" in note for note in result.notes)
    result = cs.bound(way(unit).functions, {}, "task.c:entry", {}, dynamic={"vla": 100})
    assert result.gaps == () and result.depth == 8 + 24 + 100
    assert result.path == (("task.c:entry", 8), ("vla", 124))


def test_wrapped_calls_resolve_as_the_final_link_resolves_them() -> None:
    bitcraze = ci("deck.c", [("static:entry", 8), ("motorsStop", 4)],
                  [("static:entry", "spiExchange"), ("static:entry", "motorsStop")])
    driver = ci("spi.c", [("spiExchange", 1000)], [])
    app = ci("fake.c", [("__wrap_spiExchange", 64), ("__wrap_motorsStop", 2000)],
             [("__wrap_spiExchange", "__real_spiExchange")])
    functions = way(bitcraze, driver, app, wraps=WRAPS).functions
    entry = functions["/src/deck.c:entry"]
    # spiExchange is wrapped; motorsStop is defined in the same unit, which --wrap cannot see.
    assert entry.calls == {"__wrap_spiExchange", "motorsStop"}
    assert functions["__wrap_spiExchange"].calls == {"spiExchange"}
    assert cs.bound(functions, {}, "deck.c:entry", {}).depth == 8 + 64 + 1000


DISASSEMBLY = """
08000100 <__adddf3>:
 8000100:\tpush\t{r4, r5, lr}
 8000102:\tvpush\t{d8-d9}
 8000106:\tsub\tsp, #16
 8000108:\tbl\t8000200 <helper>
 800010c:\tbne.n\t8000100 <__adddf3>
 800010e:\tb.n\t8000110 <__adddf3+0x10>
 8000110:\tpop\t{r4, r5, pc}

08000200 <helper>:
 8000200:\tstmdb\tsp!, {r4, r5, r6, r7, r8, r9, sl, lr}
 8000204:\tsub.w\tsp, sp, #600
 8000208:\tbx\tlr

08000300 <jumper>:
 8000300:\tsub\tsp, r3
 8000302:\tblx\tr3
"""
SYMBOLS = "08000100 T __adddf3\n08000100 T __aeabi_dadd\n08000201 T helper\n08000300 t jumper\n"


def test_library_frames_come_from_the_disassembly_with_aliases() -> None:
    image = cs.parse_disassembly(DISASSEMBLY, SYMBOLS)
    assert image["__adddf3"].frame == 12 + 16 + 16
    assert image["__adddf3"].calls == {"helper"}
    assert image["helper"].frame == 32 + 600
    assert image["__aeabi_dadd"] is image["__adddf3"]
    unit = ci("task.c", [("static:entry", 8)], [("static:entry", "__aeabi_dadd"), ("static:entry", "memcpy")])
    result = cs.bound(cs.build_graph([cs.parse_ci(unit)], ()), image, "task.c:entry", {})
    assert result.depth == 8 + 44 + 632 and result.gaps == ()
    assert any("__aeabi_dadd 44" in note for note in result.notes)
    assert any("expanded inline" in note and "memcpy" in note for note in result.notes)


def test_a_dynamic_or_indirect_disassembled_function_is_a_gap() -> None:
    image = cs.parse_disassembly(DISASSEMBLY, SYMBOLS)
    unit = ci("task.c", [("static:entry", 8)], [("static:entry", "jumper")])
    gaps = cs.bound(cs.build_graph([cs.parse_ci(unit)], ()), image, "task.c:entry", {}).gaps
    assert any("dynamic stack adjustment" in gap for gap in gaps)
    assert any("blx r3" in gap for gap in gaps)


def test_the_stack_size_comes_from_the_build_config_in_words() -> None:
    task = cs.Task("app", "task.c:entry", "CONFIG_APP_STACKSIZE", None, 0.0, "synthetic")
    stack_budget = cs.StackBudget(8, "synthetic", [task], {}, {})
    lines, good = cs.report(stack_budget, {"core": way(CHAIN)})
    assert good and "stack 800 B (CONFIG_APP_STACKSIZE 200 words)" in lines[1]
    config = "# CONFIG_X is not set\nCONFIG_APP_STACKSIZE=1024\n"
    assert cs.config_value(config, "CONFIG_APP_STACKSIZE") == 1024
    assert cs.config_value("", "CONFIG_APP_STACKSIZE") is None


def test_the_budget_loads_and_rejects_an_ambiguous_entry(tmp_path: Path) -> None:
    loaded = cs.load_stack_budget(BUDGET)
    assert [t.name for t in loaded.tasks] == ["app", "sensors", "lps"] and loaded.context == 208
    assert loaded.dynamic == {"bmi088_get_accel_regs": 8, "bmp3_get_regs": 8}
    assert "assertFail" in loaded.cuts
    bad = tmp_path / "size.toml"
    bad.write_text(BUDGET.read_text().replace('targets = ["link_task.c:emit"]',
                                              'targets = ["link_task.c:emit"]\nbound = 64'))
    with pytest.raises(FixtureError, match="exactly one of targets and bound"):
        cs.load_stack_budget(bad)


def built_way(name: str) -> cs.Way:
    directory = BUILD / name
    if not (directory / "cf2.elf").is_file():
        pytest.fail(f"{directory}/cf2.elf is missing: build it with `make cf-app` (make test does, "
                    "before pytest)")
    return cs.load_way(directory, WRAPS)


@pytest.fixture(scope="module")
def built() -> dict[str, cs.Way]:
    return {name: built_way(name) for name in ("core", "fork")}


def test_both_builds_hold_the_stack_budget_without_a_gap(built: dict[str, cs.Way]) -> None:
    lines, good = cs.report(cs.load_stack_budget(BUDGET), built)
    assert good, "\n".join(lines)
    assert not any(line.startswith("    gap:") for line in lines)


def test_the_named_indirect_targets_are_the_only_ones(built: dict[str, cs.Way]) -> None:
    """The budget resolves the encoder's emit and the core's clock by naming the one function each
    is given: that holds only while link_tx_init and fc_set_exec_clock have the callers it says."""
    for name, build in built.items():
        callers = {f.name for f in build.functions.values() if "link_tx_init" in f.calls}
        assert callers == {"appMain"}, name
        clock = {f.name for f in build.functions.values() if "fc_set_exec_clock" in f.calls}
        assert clock == ({"app_glue_init"} if name == "core" else set()), name
        assert not any("eventTriggerRegisterCallback" in f.calls for f in build.functions.values()), name
        assert "spi_burst_read" not in build.image, name  # the SPI BMI088 driver is not linked
        attach = {f.name.partition(":")[0] for f in build.functions.values()
                  if any(c.startswith("dwAttach") and c.endswith("Handler") for c in f.calls)}
        assert attach == {"locodeck.c"}, name
        engine = {f.name for f in build.functions.values() if "tdoaEngineInit" in f.calls}
        assert engine == {"lpsTdoa2Tag.c:Initialize", "lpsTdoa3Tag.c:Initialize"}, name


def reached(build: cs.Way, entry: str) -> set[str]:
    """Every function the direct calls reach from ``entry`` (keys)."""
    keys = [k for k, f in build.functions.items() if f.name == entry]
    seen: set[str] = set()
    while keys:
        key = keys.pop()
        if key not in seen and key in build.functions:
            seen.add(key)
            keys.extend(build.functions[key].calls)
    return seen


def test_the_bounded_buffers_have_the_callers_the_budget_says(built: dict[str, cs.Way]) -> None:
    """[[stack.dynamic]] bounds two variable-length buffers by what their callers on the sensors
    task read (6 bytes each): that holds only while these are their only callers there."""
    for name, build in built.items():
        on_task = reached(build, "sensors_bmi088_bmp3xx.c:sensorsTask")
        for callee, caller in (("bmi088_get_accel_regs", "bmi088_get_accel_data"),
                               ("bmp3_get_regs", "bmp3_get_sensor_data")):
            callers = {build.functions[k].name for k in on_task if callee in build.functions[k].calls}
            assert callers == {caller}, (name, callee, callers)
