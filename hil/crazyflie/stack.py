# SPDX-License-Identifier: GPL-3.0-or-later
"""The Crazyflie app's static stack bound: the deepest call path of each app task, from GCC's call graph.

``make cf-app`` compiles every object of the image (Bitcraze's, FreeRTOS's, the app's) with
``-fstack-usage -fcallgraph-info=su``, which writes a ``.ci`` file (VCG) next to each ``.o``: the
unit's functions with their frame sizes and every call, an indirect one as a call to
``__indirect_call``. ``python -m hil.crazyflie.stack <size.toml> core=<dir> fork=<dir> --wrap X ...``
(``make cf-app-stack``) reads them for each way's build directory (``build/crazyflie/<way>``: its
``app/`` tree, ``app/build/.config`` and ``cf2.elf``) and, for each task of the budget's ``[stack]``
section, sums the frames along the deepest path from the task's entry, adds the context a task
switch stacks and checks the total against the task's stack less its margin. Exit status 1 when a
task is over its limit or its bound has a gap; the report then names the deepest path and the gap.

How calls resolve, as the final link resolves them:

- a call to a name the same unit defines goes there (a static function's ``.ci`` title is
  ``<file>:<name>``, a global's its name);
- otherwise a call to a name the linker wraps (``--wrap``) goes to ``__wrap_<name>``, and a call to
  ``__real_<name>`` to the real one;
- a function no ``.ci`` defines (libgcc, newlib, assembly) is read from the image's disassembly: its
  frame is the sum of every stack-decrementing instruction in its body (``push``, ``stmdb sp!``,
  ``vpush``, ``sub sp``), an upper bound, and its calls are its ``bl``/``b.w`` to function starts;
  a name the image does not hold at all was expanded inline (``__builtin_memcpy``) and costs nothing.

Gaps are reported, never skipped: a recursion (the cycle is named) unless it re-enters a function
the budget's ``[[stack.cut]]`` names (a fatal path such as Bitcraze's ``assertFail``: its whole call
tree is counted once, with the calls back into it from inside that tree left out, and listed); a
``dynamic`` frame GCC could not bound (``dynamic,bounded`` is bounded by GCC and listed); an
indirect call in a reached function that the budget's ``[[stack.indirect]]`` does not resolve,
either to the named functions it can reach or to a stated bound in bytes; an indirect call or a
dynamic ``sub sp`` in a disassembled function. A ``dynamic`` frame is bounded by the budget's
``[[stack.dynamic]]`` (bytes on top of GCC's fixed part), and listed.

Budget format, in fixtures/budgets/crazyflie/size.toml (every problem is a FixtureError)::

    [stack]
    context = 208                  # bytes a task switch stacks on the task's stack
    context_source = "..."
    [[stack.task]]
    name = "app"
    entry = "app_handler.c:appTask"     # <file>:<name> for a static function, <name> for a global
    stack_config = "CONFIG_APP_STACKSIZE"   # words, read from the build's .config; or stack_words = 1024
    margin = 0.25                  # the bound plus context must leave this fraction of the stack free
    rationale = "..."
    [[stack.indirect]]
    function = "linkframe.c:emit"  # the function holding the indirect call
    targets = ["link_task.c:emit"] # what it can call; or bound = 128 (bytes) for the whole call
    rationale = "..."
    [[stack.cut]]
    function = "assertFail"        # calls back into it from inside its own call tree are not followed
    rationale = "..."
    [[stack.dynamic]]
    function = "bmp3_get_regs"     # a dynamic frame (a variable-length array): GCC's fixed part plus
    bound = 8                      # this many bytes at most
    rationale = "..."
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from emulator.errors import FixtureError
from emulator.fixture import check_keys, integer, number, read_toml, text
from hil.crazyflie.size import run_tool

INDIRECT = "__indirect_call"
WORD = 4
"""FreeRTOS's StackType_t on the Cortex-M4F port: stack sizes are in 32-bit words."""
_MAX = 1 << 20

_NODE = re.compile(r'^node: \{ title: "([^"]*)" label: "([^"]*)"')
_EDGE = re.compile(r'^edge: \{ sourcename: "([^"]*)" targetname: "([^"]*)"(?: label: "([^"]*)")?')
_FRAME = re.compile(r"^(\d+) bytes \(([a-z,]+)\)$")
_ASM_FUNCTION = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
_NM_SYMBOL = re.compile(r"^([0-9a-f]+) [TtWw] (\S+)$")
_ASM_INSN = re.compile(r"^\s*[0-9a-f]+:\s+(\S+)\s*(.*)$")
_ASM_CALL = re.compile(r"^(?:bl|b\.w|b)(?:\.[nw])?$")
_ASM_TARGET = re.compile(r"<([^+>]+)>$")
_ASM_SUB_SP = re.compile(r"^sp, (?:sp, )?#(\d+)")


@dataclass
class Function:
    """One function of the image: its frame, where it is, and whom it calls (keys, resolved)."""

    key: str
    name: str
    """``<file>:<name>`` for a static function (a file's basename), ``<name>`` for a global."""
    where: str
    frame: int
    qualifier: str
    """GCC's: "static", "dynamic", "dynamic,bounded"; or "disassembly" (no .ci defines it)."""
    calls: set[str] = field(default_factory=set)
    indirect: list[str] = field(default_factory=list)
    """The call sites of its indirect calls."""


@dataclass(frozen=True)
class Unit:
    """One ``.ci`` file: the functions it defines and its calls (source title, target title, site)."""

    defined: Mapping[str, tuple[str, str, int, str]]
    edges: Sequence[tuple[str, str, str]]


def display(title: str) -> str:
    """A ``.ci`` title as reports and budgets name it: ``<basename>:<name>`` for a static function."""
    path, sep, name = title.rpartition(":")
    return f"{Path(path).name}:{name}" if sep else title


def parse_ci(content: str) -> Unit:
    """The functions (title -> name, where, frame bytes, qualifier) and calls of one .ci file."""
    defined: dict[str, tuple[str, str, int, str]] = {}
    edges: list[tuple[str, str, str]] = []
    for line in content.splitlines():
        node = _NODE.match(line)
        if node is not None:
            parts = node.group(2).split("\\n")
            frame = _FRAME.match(parts[-1]) if len(parts) == 3 else None
            if frame is not None:
                title = node.group(1)
                defined[title] = (display(title), parts[1], int(frame.group(1)), frame.group(2))
            continue
        edge = _EDGE.match(line)
        if edge is not None:
            edges.append((edge.group(1), edge.group(2), edge.group(3) or ""))
    return Unit(defined, edges)


def _registers(operands: str) -> int:
    """How many registers a ``{r4, r5-r7, lr}`` list names (d registers count twice)."""
    inside = operands[operands.find("{") + 1:operands.find("}")]
    words = 0
    for item in inside.split(","):
        first, _, last = item.strip().partition("-")
        size = 2 if first.startswith("d") else 1
        count = int(last[1:]) - int(first[1:]) + 1 if last and first[1:].isdigit() else 1
        words += size * count
    return words


def parse_disassembly(content: str, symbols: str = "") -> dict[str, Function]:
    """Functions of ``objdump -d --no-show-raw-insn`` output (frame upper bound, calls, gaps) by name;
    with ``nm`` output, also by every other name of the same address (objdump labels an address
    once: libgcc's ``__aeabi_dadd`` is ``__adddf3``)."""
    functions: dict[str, Function] = {}
    at: dict[int, Function] = {}
    current: Function | None = None
    for line in content.splitlines():
        start = _ASM_FUNCTION.match(line)
        if start is not None:
            name = start.group(2)
            current = functions.setdefault(name, Function(name, name, "disassembly", 0, "disassembly"))
            at.setdefault(int(start.group(1), 16), current)
            continue
        insn = _ASM_INSN.match(line) if current is not None else None
        if current is None or insn is None:
            continue
        mnemonic, operands = insn.group(1), insn.group(2)
        pushes = mnemonic.startswith("stmdb") and operands.startswith("sp!")
        if mnemonic in ("push", "push.w", "vpush") or pushes:
            current.frame += WORD * _registers(operands)
        elif mnemonic in ("sub", "sub.w", "subw", "subs") and operands.startswith("sp,"):
            immediate = _ASM_SUB_SP.match(operands)
            if immediate is None:
                current.qualifier = "dynamic"
            else:
                current.frame += int(immediate.group(1))
        elif _ASM_CALL.match(mnemonic):
            target = _ASM_TARGET.search(operands)
            if target is not None and target.group(1) != current.key:
                current.calls.add(target.group(1))
        elif mnemonic in ("blx", "bx") and operands.split()[0] != "lr":
            current.indirect.append(f"{current.key}: {mnemonic} {operands}")
    for line in symbols.splitlines():
        symbol = _NM_SYMBOL.match(line)
        alias = at.get(int(symbol.group(1), 16) & ~1) if symbol is not None else None
        if symbol is not None and alias is not None:
            functions.setdefault(symbol.group(2), alias)
    return functions


def build_graph(units: Iterable[Unit], wraps: Iterable[str]) -> dict[str, Function]:
    """Every function the units define, its calls resolved as the final link resolves them. A global
    defined twice (a weak and a strong definition) keeps the larger frame and both sets of calls."""
    wrapped = set(wraps)
    functions: dict[str, Function] = {}
    for unit in units:
        for key, (name, where, frame, qualifier) in unit.defined.items():
            known = functions.get(key)
            if known is None:
                functions[key] = Function(key, name, where, frame, qualifier)
            elif frame > known.frame:
                known.frame, known.where, known.qualifier = frame, where, qualifier
        for source, target, site in unit.edges:
            caller = functions.get(source)
            if caller is None:
                continue
            if target == INDIRECT:
                caller.indirect.append(display(site) if site else caller.name)
            elif target.startswith("__real_"):
                caller.calls.add(target.removeprefix("__real_"))
            elif target not in unit.defined and target in wrapped:
                caller.calls.add(f"__wrap_{target}")
            else:
                caller.calls.add(target)
    return functions


@dataclass(frozen=True)
class Indirect:
    function: str
    targets: tuple[str, ...]
    bound: int | None
    rationale: str


@dataclass(frozen=True)
class Task:
    name: str
    entry: str
    stack_config: str | None
    stack_words: int | None
    margin: float
    rationale: str


@dataclass(frozen=True)
class StackBudget:
    context: int
    context_source: str
    tasks: Sequence[Task]
    indirect: Mapping[str, Indirect]
    cuts: Mapping[str, str]
    """Function -> why a call back into it from inside its own call tree is not followed."""
    dynamic: Mapping[str, int] = field(default_factory=dict)
    """Function with a dynamic frame -> the most its variable part takes (bytes)."""


def load_stack_budget(path: str | Path) -> StackBudget:
    """The ``[stack]`` section of the size budget (FixtureError naming the field on any problem)."""
    where, doc = read_toml(path)
    stack = doc.get("stack")
    if not isinstance(stack, dict):
        raise FixtureError(where, "stack", "must be a table")
    check_keys(stack, where, "stack", required=("context", "context_source", "task"),
               optional=("indirect", "cut", "dynamic"))
    tasks: list[Task] = []
    for i, table in enumerate(_tables(stack["task"], where, "stack.task")):
        at = f"stack.task[{i}]"
        check_keys(table, where, at, required=("name", "entry", "margin", "rationale"),
                   optional=("stack_config", "stack_words"))
        if ("stack_config" in table) == ("stack_words" in table):
            raise FixtureError(where, at, "needs exactly one of stack_config and stack_words")
        margin = number(table["margin"], where, f"{at}.margin")
        if not 0.0 <= margin < 1.0:
            raise FixtureError(where, f"{at}.margin", f"must be in [0, 1), got {margin}")
        tasks.append(Task(
            text(table["name"], where, f"{at}.name"), text(table["entry"], where, f"{at}.entry"),
            text(table["stack_config"], where, f"{at}.stack_config") if "stack_config" in table else None,
            integer(table["stack_words"], where, f"{at}.stack_words", 1, _MAX)
            if "stack_words" in table else None,
            margin, text(table["rationale"], where, f"{at}.rationale")))
    indirect: dict[str, Indirect] = {}
    for i, table in enumerate(_tables(stack.get("indirect", []), where, "stack.indirect")):
        at = f"stack.indirect[{i}]"
        check_keys(table, where, at, required=("function", "rationale"), optional=("targets", "bound"))
        if ("targets" in table) == ("bound" in table):
            raise FixtureError(where, at, "needs exactly one of targets and bound")
        function = text(table["function"], where, f"{at}.function")
        targets = table.get("targets", [])
        if not isinstance(targets, list) or ("targets" in table and not targets):
            raise FixtureError(where, f"{at}.targets", "must be a non-empty list of function names")
        indirect[function] = Indirect(
            function, tuple(text(t, where, f"{at}.targets[{k}]") for k, t in enumerate(targets)),
            integer(table["bound"], where, f"{at}.bound", 0, _MAX) if "bound" in table else None,
            text(table["rationale"], where, f"{at}.rationale"))
    cuts: dict[str, str] = {}
    for i, table in enumerate(_tables(stack.get("cut", []), where, "stack.cut")):
        at = f"stack.cut[{i}]"
        check_keys(table, where, at, required=("function", "rationale"))
        function = text(table["function"], where, f"{at}.function")
        cuts[function] = text(table["rationale"], where, f"{at}.rationale")
    dynamic: dict[str, int] = {}
    for i, table in enumerate(_tables(stack.get("dynamic", []), where, "stack.dynamic")):
        at = f"stack.dynamic[{i}]"
        check_keys(table, where, at, required=("function", "bound", "rationale"))
        text(table["rationale"], where, f"{at}.rationale")
        function = text(table["function"], where, f"{at}.function")
        dynamic[function] = integer(table["bound"], where, f"{at}.bound", 0, _MAX)
    return StackBudget(integer(stack["context"], where, "stack.context", 0, _MAX),
                       text(stack["context_source"], where, "stack.context_source"), tasks, indirect, cuts,
                       dynamic)


def _tables(value: object, where: str, at: str) -> list[dict[str, object]]:
    if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
        raise FixtureError(where, at, f"must be [[{at}]] tables")
    return value


@dataclass(frozen=True)
class Bound:
    """A task's worst case: the deepest path (function, frame) and every gap on the way."""

    depth: int
    path: tuple[tuple[str, int], ...]
    gaps: tuple[str, ...]
    notes: tuple[str, ...]


Deepest = tuple[int, tuple[tuple[str, int], ...]]


class _Walk:
    """Depth-first search for the deepest path, with memo; gaps and notes collected on the way. Inside
    a cut function's call tree (``inside``), calls back into it are left out; that tree has a memo of
    its own, since its depths differ from the same functions' depths outside it."""

    def __init__(self, functions: Mapping[str, Function], image: Mapping[str, Function],
                 indirect: Mapping[str, Indirect], cuts: Iterable[str], dynamic: Mapping[str, int]) -> None:
        self.functions = dict(functions)
        self.dynamic = dynamic
        self.image = image
        self.indirect = indirect
        self.cuts = frozenset(cuts)
        self.by_name: dict[str, list[str]] = {}
        for key, function in functions.items():
            self.by_name.setdefault(function.name, []).append(key)
        self.memo: dict[tuple[frozenset[str], str], Deepest] = {}
        self.active: list[tuple[frozenset[str], str]] = []
        self.gaps: list[str] = []
        self.notes: list[str] = []
        self.disassembled: dict[str, int] = {}
        self.inline: set[str] = set()
        self.cut_callers: dict[str, set[str]] = {}

    def lookup(self, name: str) -> str | None:
        keys = self.by_name.get(name, [])
        if len(keys) > 1:
            self.gaps.append(f"{name!r} names {len(keys)} functions: {', '.join(sorted(keys))}")
        if keys:
            return keys[0]
        return self.from_image(name)

    def from_image(self, key: str) -> str | None:
        if key in self.functions:
            return key
        function = self.image.get(key)
        if function is None:
            return None
        self.functions[key] = function
        self.by_name.setdefault(key, []).append(key)
        self.disassembled[key] = function.frame
        if function.qualifier == "dynamic":
            self.gaps.append(f"{key}: a dynamic stack adjustment in the disassembly (unbounded)")
        for site in function.indirect:
            self.gaps.append(f"indirect call with unknown target in the disassembly, {site}")
        return key

    def callees(self, function: Function) -> list[str]:
        keys: list[str] = []
        for call in sorted(function.calls):
            key = self.from_image(call)
            if key is None:
                self.inline.add(call)
            else:
                keys.append(key)
        if function.indirect and function.qualifier != "disassembly":
            resolved = self.indirect.get(function.name)
            sites = ", ".join(sorted(set(function.indirect)))
            if resolved is None:
                self.gaps.append(f"{function.name}: indirect call ({sites}) with no targets or bound in "
                                 "[[stack.indirect]]")
            elif resolved.bound is not None:
                bound_key = f"<indirect call of {function.name}, bound>"
                self.functions[bound_key] = Function(bound_key, bound_key, "budget", resolved.bound, "bound")
                keys.append(bound_key)
            else:
                for target in resolved.targets:
                    key = self.lookup(target)
                    if key is None:
                        self.gaps.append(f"{function.name}: indirect target {target!r} is not in the image")
                    else:
                        keys.append(key)
        return keys

    def deepest(self, key: str, inside: frozenset[str] = frozenset()) -> Deepest:
        function = self.functions[key]
        if function.name in self.cuts:
            inside = inside | {function.name}
        if (inside, key) in self.memo:
            return self.memo[(inside, key)]
        frame = function.frame
        if function.qualifier == "dynamic" and function.name in self.dynamic:
            frame += self.dynamic[function.name]
            self.notes.append(f"{function.name}: dynamic frame, {function.frame} B + at most "
                              f"{self.dynamic[function.name]} B ([[stack.dynamic]])")
        elif function.qualifier == "dynamic":
            self.gaps.append(f"{function.name} ({function.where}): a dynamic frame GCC cannot bound")
        elif function.qualifier == "dynamic,bounded":
            self.notes.append(f"{function.name}: dynamic frame, bounded by GCC at {function.frame} B")
        self.active.append((inside, key))
        best: Deepest = (0, ())
        for callee in self.callees(function):
            if self.functions[callee].name in inside:
                self.cut_callers.setdefault(self.functions[callee].name, set()).add(function.name)
                continue
            if (inside, callee) in self.active:
                cycle = [k for _, k in self.active[self.active.index((inside, callee)):]] + [callee]
                self.gaps.append("recursion: " + " > ".join(self.functions[k].name for k in cycle))
                continue
            below = self.deepest(callee, inside)
            if below[0] > best[0]:
                best = below
        self.active.pop()
        result = (frame + best[0], ((function.name, frame), *best[1]))
        self.memo[(inside, key)] = result
        return result


def bound(functions: Mapping[str, Function], image: Mapping[str, Function], entry: str,
          indirect: Mapping[str, Indirect], cuts: Iterable[str] = (), dynamic: Mapping[str, int] | None = None
          ) -> Bound:
    """The deepest path from ``entry`` (a name as the budget gives it) and the gaps of its bound."""
    walk = _Walk(functions, image, indirect, cuts, dynamic or {})
    key = walk.lookup(entry)
    if key is None:
        return Bound(0, (), (f"the entry {entry!r} is not in the image",), ())
    depth, path = walk.deepest(key)
    notes = sorted(set(walk.notes))
    if walk.disassembled:
        notes.append("from the disassembly (no .ci; the sum of its stack-decrementing instructions): " +
                     ", ".join(f"{name} {frame}" for name, frame in sorted(walk.disassembled.items())))
    if walk.inline:
        notes.append(f"not in the image (expanded inline), 0 B: {', '.join(sorted(walk.inline))}")
    notes += [f"{cut}: the calls back into it from inside its call tree are not followed ([[stack.cut]]): "
              f"{', '.join(sorted(callers))}" for cut, callers in sorted(walk.cut_callers.items())]
    return Bound(depth, path, tuple(dict.fromkeys(walk.gaps)), tuple(notes))


def config_value(config: str, symbol: str) -> int | None:
    """An integer ``SYMBOL=value`` of a Kconfig ``.config`` text (None if it is not set)."""
    match = re.search(rf"^{re.escape(symbol)}=(\d+)$", config, re.MULTILINE)
    return int(match.group(1)) if match is not None else None


@dataclass(frozen=True)
class Way:
    """What one way's build gives the check: its call graph, its image's functions, its .config."""

    functions: Mapping[str, Function]
    image: Mapping[str, Function]
    config: str


def load_way(directory: Path, wraps: Iterable[str], objdump: str = "arm-none-eabi-objdump",
             nm: str = "arm-none-eabi-nm") -> Way:
    """A way's build directory (build/crazyflie/<way>): every .ci beside its .o under app/, the
    image's disassembly and symbols, and app/build/.config."""
    app = directory / "app"
    units = [parse_ci(ci.read_text()) for ci in sorted(app.rglob("*.ci")) if ci.with_suffix(".o").is_file()]
    if not units:
        raise RuntimeError(f"no .ci files under {app}: build with make cf-app (-fcallgraph-info=su)")
    elf = str(directory / "cf2.elf")
    disassembly, symbols = (run_tool([tool, *flags, elf]) for tool, flags in
                            ((objdump, ["-d", "--no-show-raw-insn"]), (nm, ["--defined-only"])))
    return Way(build_graph(units, wraps), parse_disassembly(disassembly, symbols),
               (app / "build" / ".config").read_text())


def report(budget: StackBudget, ways: Mapping[str, Way]) -> tuple[list[str], bool]:
    """The report lines (each task's bound, limit, deepest path, gaps) and whether every task holds."""
    lines = [f"cf-app stack (static bound from -fcallgraph-info=su; context {budget.context} B per task "
             "switch: [stack].context_source)"]
    machine: list[str] = []
    failures: list[str] = []
    good = True
    for way_name, way in ways.items():
        for task in budget.tasks:
            words = task.stack_words if task.stack_words is not None else \
                config_value(way.config, task.stack_config or "")
            if words is None:
                lines.append(f"  {way_name:<5} {task.name}: {task.stack_config} is not in the build's "
                             ".config  FAIL")
                good = False
                continue
            result = bound(way.functions, way.image, task.entry, budget.indirect, budget.cuts, budget.dynamic)
            size = words * WORD
            limit = int(size * (1.0 - task.margin))
            total = result.depth + budget.context
            ok = total <= limit and not result.gaps
            good &= ok
            source = task.stack_config if task.stack_config is not None else "stack_words"
            verdict = "ok" if ok else ("OVER BUDGET" if total > limit else "GAP")
            lines.append(f"  {way_name:<5} {task.name}: {total} B = {result.depth} B deepest path + "
                         f"{budget.context} B context; stack {size} B ({source} {words} words), limit "
                         f"{limit} B ({task.margin:.0%} margin)  {verdict}")
            lines.append("    deepest path: " + " > ".join(f"{name} {frame}" for name, frame in result.path))
            lines += [f"    gap: {gap}" for gap in result.gaps]
            lines += [f"    note: {note}" for note in result.notes]
            machine.append(f"CFAPP {way_name}.stack.{task.name} {total}")
            if not ok:
                failures.append(f"cf-app stack: {way_name} {task.name}: " + (
                    f"{total} B over its limit of {limit} B along " if total > limit else
                    f"{len(result.gaps)} gap(s) in the bound of {total} B (listed above) along ") +
                    " > ".join(name for name, _ in result.path))
    return lines + machine + failures, good


def _way_arg(arg: str) -> tuple[str, Path]:
    way, sep, path = arg.partition("=")
    if not sep or not way:
        raise argparse.ArgumentTypeError(f"{arg!r} is not <way>=<build directory>")
    return way, Path(path)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil.crazyflie.stack", description=__doc__.split("\n")[0])
    parser.add_argument("budget", type=Path)
    parser.add_argument("ways", nargs="+", type=_way_arg, metavar="way=build/crazyflie/<way>")
    parser.add_argument("--wrap", action="append", default=[], help="a symbol the final link wraps")
    parser.add_argument("--objdump", default="arm-none-eabi-objdump")
    args = parser.parse_args(argv)
    try:
        budget = load_stack_budget(args.budget)
        ways = {name: load_way(directory, args.wrap, args.objdump) for name, directory in args.ways}
    except (FixtureError, RuntimeError, OSError) as error:
        print(f"cf-app stack: {error}", file=sys.stderr)
        return 2
    lines, good = report(budget, ways)
    print("\n".join(lines))
    return 0 if good else 1


if __name__ == "__main__":
    sys.exit(main())
