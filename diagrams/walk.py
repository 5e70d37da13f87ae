#!/usr/bin/env python3
"""The main job: walk the paper's 20-axis biped and write the results folder.

    python diagrams/walk.py --help
    python diagrams/walk.py --duration 10 --velocity 0.25 --step-period 0.5 --out results/run1

Writes log.npz, summary.json, config.yaml and the figures zmp.png (paper Fig. 8), com.png
(Fig. 9) and forces.png into --out (default results/<YYYYmmdd-HHMMSS>, with results/latest
pointing at it) and prints a summary table. Exit status 0 walked, 1 fell, 2 bad arguments.
The command line lives in biped_drake.cli (also installed as the ``biped-walk`` command).
"""

import sys

from biped_drake.cli import walk_main

main = walk_main  # walk.main(argv) -> exit status, for scripts and tests

if __name__ == "__main__":
    sys.exit(walk_main(prog="walk.py"))
