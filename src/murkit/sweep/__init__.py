"""Monte-Carlo sweeps over a scenario's declared uncertainties, on Dask (spec 00, ``murkit sweep``).

- :mod:`murkit.sweep.uncertainty`: the ``uncertainties:`` section (schema, validation), seeds and draws;
- :mod:`murkit.sweep.plan`: the nominal scenario and each sample's scenario;
- :mod:`murkit.sweep.sample`: what a worker runs (one sample, a batch of samples in one task);
- :mod:`murkit.sweep.runner`: batches of samples as Dask tasks, per-sample files, resume;
- :mod:`murkit.sweep.aggregate`: percentile bands, end metrics, summary.

Dask is imported only inside the functions that use it.
"""

from murkit.sweep.aggregate import PERCENTILES, aggregate, percentile_bands, time_grid
from murkit.sweep.plan import SweepPlan, load_sweep, plan_from_dict, sample_document, sample_scenario
from murkit.sweep.runner import (
    SweepRun,
    resume_folder,
    run_sample,
    run_sweep,
    start_folder,
    sweep_client,
)
from murkit.sweep.sample import SampleJob, SampleOutcome, run_batch
from murkit.sweep.uncertainty import (
    Metric,
    SweepSpec,
    UncertainParameter,
    draw_values,
    parse_uncertainties,
    sample_seed,
)

__all__ = [
    "PERCENTILES",
    "Metric",
    "SampleJob",
    "SampleOutcome",
    "SweepPlan",
    "SweepRun",
    "SweepSpec",
    "UncertainParameter",
    "aggregate",
    "draw_values",
    "load_sweep",
    "parse_uncertainties",
    "percentile_bands",
    "plan_from_dict",
    "resume_folder",
    "run_batch",
    "run_sample",
    "run_sweep",
    "sample_document",
    "sample_scenario",
    "sample_seed",
    "start_folder",
    "sweep_client",
    "time_grid",
]
