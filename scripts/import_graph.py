"""The import graph of transzone's own modules, and the rules it must keep.

Every import of `solver`, `cache` and `app` (module-level or inside a function:
a lazy import is still a dependency) is read from the source with `ast`. The
layers, lowest first:

    solver  <  cache  <  app.quantities, app.outputs, app.vehicles, app.profiles,
            app.userfiles  <  app.figures  <  app.export  <  app.web  <  app.cli

A module may import its own layer and the layers below it, never one above (the
figures never import the web app or the command line; `cache` and `solver` never
import `app`), and the modules' graph has no circle. Prints the edges between
layers with their counts and every violation; exits 1 if there is one.

    python3 scripts/import_graph.py [--modules]   # --modules: every module's imports
"""

from __future__ import annotations

import argparse
import ast
import graphlib
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("solver", "cache", "app")
LAYERS = (
    ("solver",),
    ("cache",),
    ("app.quantities", "app.outputs", "app.vehicles", "app.profiles", "app.userfiles"),
    ("app.figures",),
    ("app.export",),
    ("app.web",),
    ("app.cli",),
)


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path, name: str, modules: set[str]) -> set[str]:
    """The project modules that the module `name` (file `path`) imports."""
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        targets = []
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = name.split(".")
                pkg = pkg if is_package else pkg[:-1]
                pkg = pkg[: len(pkg) - (node.level - 1)]
                base = ".".join([*pkg, base] if base else pkg)
            # `from pkg import mod` imports the module pkg.mod when there is one
            targets = [
                f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                for a in node.names
            ]
        for target in targets:
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def graph(root: Path = ROOT) -> dict[str, set[str]]:
    files = {
        module_name(p, root): p
        for pkg in PACKAGES
        for p in sorted((root / pkg).rglob("*.py"))
    }
    modules = set(files)
    return {name: imports_of(path, name, modules) for name, path in files.items()}


def layer(module: str) -> int:
    for rank, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return rank
    return len(LAYERS) - 1 if module == "app" else -1


def layer_name(module: str) -> str:
    rank = layer(module)
    for prefix in LAYERS[rank]:
        if module == prefix or module.startswith(prefix + "."):
            return prefix
    return module


def violations(edges: dict[str, set[str]]) -> list[str]:
    """Upward imports and circles, as sentences ('' -> no violation)."""
    found = []
    for src, targets in sorted(edges.items()):
        for dst in sorted(targets):
            if layer(dst) > layer(src):
                found.append(
                    f"upward import: {src} ({layer_name(src)}) imports {dst} "
                    f"({layer_name(dst)})"
                )
    try:
        graphlib.TopologicalSorter(edges).prepare()
    except graphlib.CycleError as exc:
        found.append("circle: " + " -> ".join(exc.args[1]))
    return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modules", action="store_true", help="every module's imports")
    args = parser.parse_args(argv)
    edges = graph()
    if args.modules:
        for src in sorted(edges):
            print(f"{src}: {', '.join(sorted(edges[src])) or '-'}")
        print()
    between = Counter(
        (layer_name(s), layer_name(d))
        for s, ds in edges.items()
        for d in ds
        if layer_name(s) != layer_name(d)
    )
    print(f"{len(edges)} modules; imports between layers (count):")
    for (src, dst), n in sorted(
        between.items(), key=lambda kv: (-layer(kv[0][0]), kv[0])
    ):
        print(f"  {src:16s} -> {dst:16s} {n:3d}")
    bad = violations(edges)
    for text in bad:
        print(text)
    print("no circle, no upward import" if not bad else f"{len(bad)} violations")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
