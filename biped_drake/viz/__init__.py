"""Seeing a walk: Meshcat live view, the offline HTML replay, the terrain drawing.

- `meshcat`: make_meshcat, the robot and marker systems, `add_visualization`, the replay;
- `terrain`: `draw_terrain`.

Imports: pydrake.geometry, pydrake.systems, biped_drake (model, control.plan, report).
"""
