"""Lines per module and the largest functions of a package tree (issue 10's before/after).

.venv/bin/python tools/codestats.py src/siad_sim_nodes/siad_sim_nodes
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, help="a package folder")
    parser.add_argument("--top", type=int, default=12, help="how many modules and functions to list")
    args = parser.parse_args(argv)
    if not args.root.is_dir():
        parser.error(f"{args.root}: not a folder")
    modules, functions = [], []
    for path in sorted(args.root.rglob("*.py")):
        text = path.read_text()
        rel = path.relative_to(args.root)
        modules.append((len(text.splitlines()), str(rel)))
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                functions.append((node.end_lineno - node.lineno + 1, f"{rel}:{node.name}"))
    print("modules:", len(modules), "lines:", sum(n for n, _ in modules))
    print("largest modules:")
    for n, name in sorted(modules, reverse=True)[: args.top]:
        print(f"  {n:5d} {name}")
    print("top-level modules:", [name for _, name in modules if "/" not in name])
    print("largest functions:")
    for n, name in sorted(functions, reverse=True)[: args.top]:
        print(f"  {n:5d} {name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
