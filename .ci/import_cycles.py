#!/usr/bin/env python3
"""Import cycles inside the library: every `crate::...` path in src/ (use lines and inline
paths, comments and doc comments ignored), resolved to the module file it names, as a graph at
two granularities: files (src/gpu/kernels/lut.rs is `gpu::kernels::lut`) and top-level modules
(`gpu`). Prints each strongly connected component of more than one node; exits 1 if any.
Usage: .ci/import_cycles.py [src-dir]"""
import os
import re
import sys

src = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "src")
modules = {}  # module path (tuple) -> file
for root, _, files in os.walk(src):
    for f in files:
        if not f.endswith(".rs"):
            continue
        rel = os.path.relpath(os.path.join(root, f), src)[:-3].split(os.sep)
        if rel[-1] in ("mod", "lib"):
            rel = rel[:-1]
        modules[tuple(rel)] = os.path.join(root, f)


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return "\n".join(re.sub(r"//.*", "", line) for line in text.splitlines())


def expand_use(body):
    """`a::{b, c::{d}}` -> [a::b, a::c::d] (enough for this crate's use lines)."""
    body = body.strip()
    m = re.match(r"^(.*?)\{(.*)\}$", body, flags=re.S)
    if not m:
        return [body]
    prefix, inner = m.group(1), m.group(2)
    parts, depth, cur = [], 0, ""
    for ch in inner:
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        depth += ch == "{"
        depth -= ch == "}"
        cur += ch
    parts.append(cur)
    out = []
    for p in parts:
        if p.strip():
            out += [prefix + q for q in expand_use(p)]
    return out


def resolve(path):
    """The longest module prefix of `path` (a list of segments)."""
    for n in range(len(path), 0, -1):
        if tuple(path[:n]) in modules:
            return tuple(path[:n])
    return None


edges = {m: set() for m in modules}
for mod, file in modules.items():
    text = strip_comments(open(file, encoding="utf-8").read())
    paths = []
    for m in re.finditer(r"\buse\s+crate::([^;]+);", text):
        paths += expand_use(m.group(1))
    for m in re.finditer(r"\bcrate::((?:\w+::)*\w+)", text):
        paths.append(m.group(1))
    # `super::x` and `self::x` inside a module name its parent's or its own children.
    for m in re.finditer(r"\bsuper::((?:\w+::)*\w+)", text):
        parent = list(mod[:-1])
        paths.append("::".join(parent + m.group(1).split("::")))
    for p in paths:
        segs = [s.strip() for s in p.split("::") if s.strip() and s.strip() not in ("self", "*")]
        segs = [re.sub(r"\s+as\s+\w+$", "", s) for s in segs]
        target = resolve(segs)
        if target is not None and target != mod:
            edges[mod].add(target)


def sccs(graph):
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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
            out.append(comp)

    sys.setrecursionlimit(10000)
    for v in graph:
        if v not in index:
            visit(v)
    return [c for c in out if len(c) > 1]


def name(m):
    return "::".join(m) or "crate"


def top(m):
    return m[:1]


# Parents and children are one module tree, not imports: an edge from a module to its own
# ancestor (a child using its parent's items) or descendant is kept, since it is still a
# dependency between files.
file_cycles = sccs(edges)
top_graph = {}
for a, bs in edges.items():
    ta = top(a)
    top_graph.setdefault(ta, set())
    for b in bs:
        tb = top(b)
        top_graph.setdefault(tb, set())
        if ta != tb and ta != () and tb != ():
            top_graph[ta].add(tb)
top_cycles = sccs(top_graph)
n_edges = sum(len(v) for v in edges.values())
print(f"{len(modules)} module files, {n_edges} edges between them")
for label, cycles in (("file", file_cycles), ("top-level module", top_cycles)):
    if not cycles:
        print(f"no {label} cycles")
    for c in cycles:
        print(f"{label} cycle: " + " <-> ".join(sorted(name(m) for m in c)))
sys.exit(1 if file_cycles or top_cycles else 0)
