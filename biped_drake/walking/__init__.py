"""The walking run as a Drake diagram: the controller's LeafSystems, the setup, the diagram,
the run and its outcome.

- `controllers`: FootstepPlanner, PostureController, LegController (thin LeafSystems);
- `setup`: the standing pose, gait, planner and references the diagram is built from;
- `diagram`: `build_walking_diagram`, `make_plant`; `monitor`: the FallMonitor;
- `run`: `run_walk`, `WalkResult`, the log and the results folder; `compare`: both plants.

Imports: pydrake.systems, biped_drake (config, control, model, sim, report, viz).
"""
