"""What a walking run measured and writes: metrics, the results folder, the figures.

- `metrics`: one definition each of the ZMP, the support-polygon margin, a fall, the slip,
  the steps; `compute_metrics` of a log;
- `results`: the results folder (log.npz, summary.json, config.yaml) and the summary table;
- `figures`: the paper's Figs 8-9 and the forces figure; `snapshots`: Fig. 7's side views.

The package re-exports the names of its modules (``from biped_drake import report;
report.compute_metrics(log)``).

Imports: numpy, matplotlib (figures only), biped_drake.gait.
"""

from biped_drake.report.figures import plot_com, plot_forces, plot_zmp, write_figures
from biped_drake.report.metrics import *  # noqa: F403
from biped_drake.report.metrics import __all__ as _metrics_all
from biped_drake.report.results import *  # noqa: F403
from biped_drake.report.results import __all__ as _results_all

__all__ = [*_metrics_all, *_results_all, "plot_com", "plot_forces", "plot_zmp", "write_figures"]
