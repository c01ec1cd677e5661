"""Draw the robot's fetch-and-deliver behaviour tree with py_trees' own dot export.

    python benchmarks/draw_fetch_tree.py [--out docs/media/fetch_tree]

writes ``OUT.dot`` (the DOT source, always) and ``OUT.svg`` (when Graphviz's ``dot`` is
installed: ``apt-get install graphviz``). The tree is built exactly as the controller builds it
for a fetch (``hoi_assist_env.robot.bt.build_tree``).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path

import py_trees

import hoi_assist_env.viz.gl  # noqa: F401  (EGL before mujoco)
from hoi_assist_env.robot import FetchDeliverController
from hoi_assist_env.robot.bt import build_tree
from hoi_assist_env.world import build_world


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="docs/media/fetch_tree", help="path without extension")
    args = parser.parse_args()
    controller = FetchDeliverController(build_world(1, seed=0), perception="oracle")
    graph = py_trees.display.dot_tree(build_tree(controller.ctx), with_blackboard_variables=False)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    dot_file = out.with_suffix(".dot")
    dot_file.write_text(graph.to_string())
    print(f"wrote {dot_file}")
    if shutil.which("dot") is None:
        print("Graphviz's dot is not installed: no SVG (apt-get install graphviz)")
        return 0
    svg = subprocess.run(["dot", "-Tsvg", str(dot_file)], check=True, capture_output=True).stdout
    out.with_suffix(".svg").write_bytes(svg)
    print(f"wrote {out.with_suffix('.svg')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
