#!/usr/bin/env python3
"""Fails if the modules of a crate import each other in a cycle.

For every `.rs` file under each given `src/` directory it collects the
modules it names (`use crate::…`, `use super::…`, `crate::a::b` paths in
code), resolves each to the deepest module file that exists, and looks for
cycles in that graph. A parent that only re-exports its children and a
child that imports a sibling through `super::sibling` make no cycle; a child
that imports an item defined in its parent's `mod.rs`, or a module that uses
the crate root's re-exports, does.

Usage: scripts/module-cycles.py host-trainer/src sim-harness/src …
"""
import re
import sys
from pathlib import Path


def modules(src: Path):
    """Module path (tuple) -> file, for lib.rs/main.rs trees."""
    found = {}
    for f in src.rglob("*.rs"):
        rel = f.relative_to(src).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "mod":
            parts = parts[:-1]
        if parts in (["lib"], ["main"]):
            parts = []
        elif parts and parts[0] == "bin":
            continue
        found[tuple(parts)] = f
    return found


def deepest(mods, path):
    """The longest prefix of `path` that is a module."""
    for n in range(len(path), -1, -1):
        if tuple(path[:n]) in mods:
            return tuple(path[:n])
    return ()


USE = re.compile(r"\buse\s+(crate|super)((?:::\w+)+)(?:::\{([^;]*)\})?")
PATH = re.compile(r"\b(crate|super)((?:::\w+)+)")


def strip(text):
    text = re.sub(r"//[^\n]*", "", text)
    # Test modules may import anything of their own file.
    cut = re.search(r"#\[cfg\(test\)\]\s*(pub(\(crate\))?\s+)?mod\s+\w+\s*\{", text)
    return text[: cut.start()] if cut else text


def edges(mods, me, text):
    out = set()
    # `child::…` paths (re-exports of a child module, or uses of it).
    for m in re.finditer(r"(?<![:\w])(\w+)::", text):
        child = tuple(me) + (m.group(1),)
        if child in mods:
            out.add(child)
    for m in PATH.finditer(text):
        root, rest = m.group(1), [p for p in m.group(2).split("::") if p]
        if root == "crate":
            base = []
        else:
            base = list(me[:-1]) if me else []
            while rest and rest[0] == "super":
                base = base[:-1]
                rest = rest[1:]
        target = deepest(mods, base + rest)
        if target != me:
            out.add(target)
    for m in USE.finditer(text):
        if not m.group(3):
            continue
        root, rest = m.group(1), [p for p in m.group(2).split("::") if p]
        base = [] if root == "crate" else (list(me[:-1]) if me else [])
        for name in re.findall(r"\b(\w+)\b", m.group(3)):
            target = deepest(mods, base + rest + [name])
            if target != me:
                out.add(target)
    return out


def check(src: Path):
    mods = modules(src)
    graph = {m: edges(mods, m, strip(f.read_text())) for m, f in mods.items()}
    # A parent's edges to its own children are re-exports and declarations.
    cycles = []
    state = {}
    stack = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
    return cycles


def main():
    bad = False
    for arg in sys.argv[1:]:
        for cycle in check(Path(arg)):
            bad = True
            names = " -> ".join("::".join(c) or "<root>" for c in cycle)
            print(f"{arg}: import cycle: {names}")
    if bad:
        sys.exit(1)
    print("no import cycles in " + ", ".join(sys.argv[1:]))


if __name__ == "__main__":
    main()
