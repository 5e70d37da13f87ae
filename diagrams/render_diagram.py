#!/usr/bin/env python3
"""Render the walking diagram's GraphViz (Diagram.GetGraphvizString) to an SVG picture.

    python diagrams/render_diagram.py [--out diagrams/walking_diagram.svg] [--max-depth D]
                                      [--with-visualization]

Builds the default walking diagram (biped_drake.build_walking_diagram with the default
WalkConfig) and pipes its GraphViz text through `dot -Tsvg` (Debian package graphviz:
`apt-get install graphviz`). --with-visualization builds it with a Meshcat (port 0), so the
visualization systems appear too once the walking diagram wires them. --max-depth limits how
deep subdiagrams are expanded (default: all).

Exit status: 0 written; 2 bad flags, or `dot` missing or failing (one line on stderr).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

PROG = "render_diagram.py"
DEFAULT_OUT = Path(__file__).resolve().parent / "walking_diagram.svg"


def graphviz_text(max_depth: int | None = None, with_visualization: bool = False) -> str:
    """Return the GraphViz source of the default walking diagram."""
    from biped_drake import build_walking_diagram
    from biped_drake.config import WalkConfig

    meshcat = None
    if with_visualization:
        from biped_drake.viz.meshcat import make_meshcat

        meshcat = make_meshcat(port=0)
    wd = build_walking_diagram(WalkConfig(), meshcat=meshcat)
    if max_depth is None:
        return wd.diagram.GetGraphvizString()
    return wd.diagram.GetGraphvizString(max_depth=max_depth)


def render_svg(dot_source: str, out: Path, dot: str) -> Path:
    """Write dot_source rendered by `dot -Tsvg` to out; return out (RuntimeError on failure)."""
    res = subprocess.run(
        [dot, "-Tsvg"], input=dot_source, capture_output=True, text=True, timeout=120
    )
    if res.returncode != 0 or "<svg" not in res.stdout:
        first = (res.stderr.strip().splitlines() or ["no SVG output"])[0]
        raise RuntimeError(f"dot -Tsvg failed (exit {res.returncode}): {first}")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(res.stdout, encoding="utf-8")
    return out


def main(argv=None) -> int:
    """Run the command line; return the exit status."""
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="SVG file to write")
    p.add_argument("--max-depth", type=int, default=None, help="subdiagram depth to expand")
    p.add_argument(
        "--with-visualization", action="store_true", help="build with a Meshcat (port 0)"
    )
    args = p.parse_args(argv)  # exits 2 with a message on bad flags
    if args.max_depth is not None and args.max_depth < 0:
        print(f"{PROG}: error: --max-depth must be >= 0, got {args.max_depth}", file=sys.stderr)
        return 2
    dot = shutil.which("dot")
    if dot is None:
        print(
            f"{PROG}: error: graphviz `dot` not found; install it (apt-get install graphviz)",
            file=sys.stderr,
        )
        return 2
    text = graphviz_text(args.max_depth, args.with_visualization)
    try:
        out = render_svg(text, args.out, dot)
    except (RuntimeError, subprocess.TimeoutExpired) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
