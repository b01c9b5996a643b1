#!/usr/bin/env python3
"""Module graph of a Rust crate's top-level modules, from its code's `crate::MODULE` paths.

usage: modgraph.py CRATE_SRC_DIR

Each `src/NAME.rs` (or `src/NAME/mod.rs`) is a node; an edge A -> B is any `crate::B` path in A's
code (`use crate::B::…`, `crate::B::f(…)`, `use crate::{B, …}`), comments and doc comments left
out (an intra-doc link is not a dependency). `lib.rs` is the root and is not a node. Prints the
edges and every strongly connected component of more than one module (a cycle); exits 1 if any.
"""
import os
import re
import sys


def strip_comments(text):
    out = []
    for line in text.split('\n'):
        # drop // comments (also /// and //!) outside string literals, crudely: the first // not
        # inside a "…" literal
        in_str = False
        cut = len(line)
        i = 0
        while i < len(line) - 1:
            c = line[i]
            if c == '"' and (i == 0 or line[i - 1] != '\\'):
                in_str = not in_str
            elif not in_str and line[i:i + 2] == '//':
                cut = i
                break
            i += 1
        out.append(line[:cut])
    return '\n'.join(out)


def modules(src):
    mods = {}
    for f in sorted(os.listdir(src)):
        p = os.path.join(src, f)
        if f.endswith('.rs') and f != 'lib.rs':
            mods[f[:-3]] = [p]
        elif os.path.isdir(p) and os.path.exists(os.path.join(p, 'mod.rs')):
            mods[f] = [os.path.join(dp, x) for dp, _, fs in os.walk(p) for x in fs if x.endswith('.rs')]
    return mods


def edges(src):
    mods = modules(src)
    g = {m: set() for m in mods}
    for m, files in mods.items():
        code = strip_comments('\n'.join(open(f).read() for f in files))
        for name in re.findall(r'\bcrate::(\w+)', code):
            if name in mods and name != m:
                g[m].add(name)
        for group in re.findall(r'\bcrate::\{([^}]*)\}', code):
            for name in re.findall(r'\b(\w+)', group):
                if name in mods and name != m:
                    g[m].add(name)
    return g


def sccs(g):
    index, low, stack, on, out, n = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else 'src'
    g = edges(src)
    for m in sorted(g):
        print(f"{m} -> {', '.join(sorted(g[m])) or '(nothing)'}")
    cycles = [c for c in sccs(g) if len(c) > 1]
    if cycles:
        for c in cycles:
            print('CYCLE:', ' <-> '.join(c))
        sys.exit(1)
    print(f'acyclic: {len(g)} modules, {sum(len(v) for v in g.values())} edges')


if __name__ == '__main__':
    main()
