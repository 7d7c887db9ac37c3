# SPDX-License-Identifier: GPL-3.0-or-later
"""Rules of the tree's shape that no other test sees: no import cycle among the bench's and the
emulator's modules, the emulator never imports the bench, nothing edits ``sys.path``, and only the
registry of DUT kinds (hil/dut/registry.py) looks at a DUT spec's scheme."""

from __future__ import annotations

import ast
from collections.abc import Iterator, Mapping
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hil", "emulator")
REGISTRY = ROOT / "hil" / "dut" / "registry.py"
SCHEMES = ("udp://", "radio://", "usb://", "serial://", "rtt://", "replay:")


def _modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the two packages."""
    found: dict[str, Path] = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def _imported(name: str, path: Path, modules: Mapping[str, Path]) -> set[str]:
    """The modules of ``modules`` that ``name`` imports anywhere in its text (function-level
    imports included: a cycle hidden in a function is still a cycle of the design)."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names if alias.name in modules)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                if full in modules:
                    out.add(full)
                elif base in modules:
                    out.add(base)
    out.discard(name)
    return out


def _cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component: list[str] = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imported(name, path, modules) for name, path in modules.items()}


def _python_files() -> Iterator[Path]:
    for path in sorted(ROOT.rglob("*.py")):
        if not {".venv", "build", "out", ".git"} & set(path.relative_to(ROOT).parts):
            yield path


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_among_the_packages() -> None:
    assert _cycles(_graph()) == []


def test_the_emulator_never_imports_the_bench() -> None:
    graph = _graph()
    wrong = {name: sorted(m for m in deps if m.startswith("hil"))
             for name, deps in graph.items() if name.startswith("emulator")}
    assert {name: deps for name, deps in wrong.items() if deps} == {}


def test_no_python_file_edits_sys_path() -> None:
    offenders = []
    for path in _python_files():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if (isinstance(node, ast.Attribute) and node.attr == "path"
                    and isinstance(node.value, ast.Name) and node.value.id == "sys"):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []


def test_only_the_registry_looks_at_a_dut_spec_scheme() -> None:
    """A spec's scheme is tested (``startswith``/``removeprefix``/``split``, or compared) in
    hil/dut/registry.py alone; elsewhere a scheme string may only build a spec."""
    offenders = []
    for path in sorted((ROOT / "hil").rglob("*.py")):
        if path == REGISTRY:
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            tested: list[ast.expr] = []
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in (
                    "startswith", "removeprefix", "partition", "split"):
                tested = node.args
            elif isinstance(node, ast.Compare):
                tested = [node.left, *node.comparators]
            for arg in tested:
                for const in ast.walk(arg):
                    if isinstance(const, ast.Constant) and isinstance(const.value, str) and \
                            const.value.startswith(SCHEMES):
                        offenders.append(f"{path.relative_to(ROOT)}:{const.lineno}: {const.value!r}")
    assert offenders == []
