"""SONFIN trainer: structure and parameter learning in float64.

Juang & Lin, IEEE TFS 6(1), 1998.

The trained network is a ``dsp.sonfin_tables.SonfinNetwork``; ``dsp.sonfin`` recalls it in any
number format.  See docs/sonfin.md.
"""

from host.sonfin.fit import TrainingError, TrainingReport, render_training_report, train_sonfin

__all__ = ["train_sonfin", "TrainingReport", "TrainingError", "render_training_report"]
