#!/usr/bin/env python3
"""The layer rules of docs/architecture.md, checked on CMake's own target graph.

  scripts/layers.py check GRAPH.dot        fail (exit 1) on a link edge the rules forbid
  scripts/layers.py includes ROOT          fail on a source file that includes a header of a
                                           module its own module may not use
  scripts/layers.py dot GRAPH.dot OUT.dot  the project's targets clustered by module, for `dot`

GRAPH.dot is what `cmake --graphviz=GRAPH.dot` writes for the whole project (scripts/module-graph
runs both steps). Every link edge between two of the project's targets is checked, private and
public alike: a private edge still puts the lower library's code into the upper one's binary.
Third-party libraries and the test programs (tests/ may use every layer) are left out.
"""
import re
import sys
from collections import defaultdict

# Module of a project target, by its name (soi_library names targets soi_<module>_<component>).
MODULE_PATTERNS = [
    (re.compile(r"^soi_common(_.*)?$"), "common"),
    (re.compile(r"^soi_proto(_.*)?$"), "proto"),
    (re.compile(r"^(soi_hw_sim_.*|soi_v4l2_shim.*|soi-sim|soi-sim-capture)$"), "hw_sim"),
    (re.compile(r"^(soi_cart_.*|soi-cartd)$"), "cart"),
    (re.compile(r"^(soi_host_.*|soi)$"), "host"),
]

# Which modules each module may link. A module always may use itself.
ALLOWED_MODULES = {
    "common": set(),
    "proto": {"common"},
    "hw_sim": {"proto", "common"},
    "cart": {"proto", "common"},
    "host": {"proto", "common"},
}

# The few edges across the layers that the architecture names, each with its reason.
ALLOWED_EDGES = [
    # `soi cart ...` and the demo drive a cart over its public API: the client of the cart's own
    # wire protocol (proto/soi/v1/cart.proto), the one part of cart that host may link.
    (re.compile(r"^soi_host_.*|^soi$"), re.compile(r"^soi_cart_api$"),
     "host drives a cart through the cart API client"),
    # Evaluation commands (render --truth, plan verification) score against the simulator's
    # truth through its one small truth-renderer interface; no production host library does
    # (`soi` hands the render controller, host/novel_view, the truth renderer as a function).
    (re.compile(r"^soi$|^soi_host_eval$"), re.compile(r"^soi_hw_sim_truth$"),
     "evaluation scores against the simulator's truth renderer"),
]

# Edges inside a module that run the wrong way: a library that must stay free of another one.
FORBIDDEN_EDGES = [
    (re.compile(r"^soi_host_render$"), re.compile(r"^soi_host_(export|calibration)$"),
     "the renderer reads runs through common's run reader, not the exporters or the calibration"),
    # The render controller (`soi render`) sits above the renderer and the prefetcher.
    (re.compile(r"^soi_host_(render|prefetch|sea)$"), re.compile(r"^soi_host_novel_view$"),
     "novel_view is the controller above render and prefetch, not a part of them"),
    # The demo runs every stage as a program; only the command line runs the demo.
    (re.compile(r"^soi_host_(?!demo$).*"), re.compile(r"^soi_host_demo$"),
     "only soi runs the demo"),
    (re.compile(r"^soi_host_demo$"), re.compile(r"^soi_host_(?!report$).*"),
     "the demo runs the host stages as `soi` processes and links only the report writer"),
]

# `"node3" [ label = "soi_proto\n(soi::proto)", shape = octagon ];` (the alias after the name)
NODE_RE = re.compile(r'^\s*"(node\d+)"\s*\[\s*label\s*=\s*"([^"\\]+)')
# `"node1" -> "node3" [ style = dotted ] // soi_cart_api -> soi_proto`
EDGE_RE = re.compile(r'^\s*"(node\d+)"\s*->\s*"(node\d+)"')


def module_of(name):
    for pattern, module in MODULE_PATTERNS:
        if pattern.match(name):
            return module
    return None


def read_graph(path):
    try:
        text = open(path, encoding="utf-8").read()
    except OSError as e:
        sys.exit(f"layers: cannot read {path}: {e.strerror}")
    names, edges = {}, set()
    for line in text.splitlines():
        m = NODE_RE.match(line)
        if m:
            names[m.group(1)] = m.group(2)
            continue
        m = EDGE_RE.match(line)
        if m:
            edges.add((m.group(1), m.group(2)))
    if not names:
        sys.exit(f"layers: {path} has no target nodes (expected the output of cmake --graphviz)")
    project = {n: names[n] for n in names if module_of(names[n])}
    result = set()
    for a, b in edges:
        if a in project and b in project:
            result.add((project[a], project[b]))
    return set(project.values()), result


def violation(a, b):
    """None when a -> b is allowed, else why not."""
    for src, dst, why in FORBIDDEN_EDGES:
        if src.match(a) and dst.match(b):
            return why
    ma, mb = module_of(a), module_of(b)
    if ma == mb or mb in ALLOWED_MODULES[ma]:
        return None
    for src, dst, _ in ALLOWED_EDGES:
        if src.match(a) and dst.match(b):
            return None
    return f"{ma} may use only {', '.join(sorted(ALLOWED_MODULES[ma] | {ma}))}"


def check(path):
    targets, edges = read_graph(path)
    bad = sorted((a, b, why) for a, b in edges if (why := violation(a, b)))
    per_module = defaultdict(int)
    for t in targets:
        per_module[module_of(t)] += 1
    print("layers: " + ", ".join(f"{m} {per_module[m]}" for m in ALLOWED_MODULES) +
          f" targets; {len(edges)} link edges between them")
    for a, b, why in bad:
        print(f"layers: forbidden edge {a} -> {b} ({module_of(a)} -> {module_of(b)}: {why})")
    if bad:
        print(f"layers: {len(bad)} forbidden edges; the rules are in docs/architecture.md "
              "(Layers) and scripts/layers.py")
        return 1
    print("layers: every edge follows the rules")
    return 0


# The module whose public headers an include names: soi/common/..., soi/v1/... (generated from
# proto/), and so on; soi/<module>/ for the others.
INCLUDE_RE = re.compile(r'^\s*#\s*include\s*[<"]soi/([a-z0-9_]+)/')
INCLUDE_MODULE = {"common": "common", "v1": "proto", "proto": "proto", "hw_sim": "hw_sim",
                  "cart": "cart", "host": "host"}
# Headers across the layers that the edges above allow, by the including file's folder.
ALLOWED_INCLUDES = [
    (re.compile(r"^host/"), re.compile(r"^soi/cart/api/api_client\.hpp$")),
    (re.compile(r"^host/(cli|eval)/"), re.compile(r"^soi/hw_sim/truth/")),
]


def includes(root):
    import os
    bad = []
    checked = 0
    for module in ALLOWED_MODULES:
        for folder, _, files in os.walk(os.path.join(root, module)):
            for name in files:
                if not name.endswith((".cpp", ".hpp", ".h", ".cc")):
                    continue
                path = os.path.join(folder, name)
                rel = os.path.relpath(path, root)
                checked += 1
                with open(path, encoding="utf-8", errors="replace") as f:
                    for number, line in enumerate(f, 1):
                        m = INCLUDE_RE.match(line)
                        if not m or m.group(1) not in INCLUDE_MODULE:
                            continue
                        used = INCLUDE_MODULE[m.group(1)]
                        if used == module or used in ALLOWED_MODULES[module]:
                            continue
                        header = line.split("<" if "<" in line else '"')[1].rstrip('">\n')
                        if any(f.match(rel) and h.match(header) for f, h in ALLOWED_INCLUDES):
                            continue
                        bad.append(f"{rel}:{number}: includes {header} ({module} -> {used})")
    for b in bad:
        print(f"layers: forbidden include {b}")
    print(f"layers: {checked} source files, {len(bad)} forbidden includes")
    return 1 if bad else 0


COLOURS = {"common": "#dbe9f6", "proto": "#e8e0f4", "hw_sim": "#f8e3c8", "cart": "#dcefdc",
           "host": "#f6dada"}


def transitive_reduction(edges):
    """The edges not implied by a longer path (the picture keeps only those)."""
    succ = defaultdict(set)
    for a, b in edges:
        succ[a].add(b)

    def reachable(start, skip):
        seen, stack = set(), [n for n in succ[start] if n != skip]
        while stack:
            n = stack.pop()
            if n not in seen:
                seen.add(n)
                stack.extend(succ[n])
        return seen

    return {(a, b) for a, b in edges if b not in reachable(a, b)}


def to_dot(path, out):
    targets, edges = read_graph(path)
    # soi_common only gathers common's components for callers that want all of them.
    targets.discard("soi_common")
    edges = {(a, b) for a, b in edges if "soi_common" not in (a, b)}
    forbidden = {(a, b) for a, b in edges if violation(a, b)}
    edges = transitive_reduction(edges) | forbidden
    lines = ["digraph modules {", '  rankdir=BT; node [shape=box, style=filled, '
             'fontname="Helvetica", fontsize=10]; edge [color="#888888", arrowsize=0.6];',
             '  label="Library targets by module (arrows: links; red: an edge the layers forbid; '
             'edges implied by longer paths left out)"; fontname="Helvetica"; fontsize=11;']
    for module in ALLOWED_MODULES:
        members = sorted(t for t in targets if module_of(t) == module)
        lines.append(f'  subgraph cluster_{module} {{ label="{module}"; fontname="Helvetica"; '
                     f'style=rounded; color="#999999";')
        for t in members:
            lines.append(f'    "{t}" [fillcolor="{COLOURS[module]}"];')
        lines.append("  }")
    for a, b in sorted(edges):
        attrs = ' [color=red, penwidth=2]' if (a, b) in forbidden else ""
        lines.append(f'  "{a}" -> "{b}"{attrs};')
    lines.append("}")
    with open(out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    return 0


def main(argv):
    if len(argv) == 3 and argv[1] == "check":
        return check(argv[2])
    if len(argv) == 3 and argv[1] == "includes":
        return includes(argv[2])
    if len(argv) == 4 and argv[1] == "dot":
        return to_dot(argv[2], argv[3])
    sys.stderr.write(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
