"""Parameter studies and Monte Carlo runs of a system on Dask (``cosim sweep``).

A :class:`Study` runs one system many times, each *run* with other values of
some parameters, and keeps one row per run: the parameter values, the metrics
computed from the run's results, whether it worked (``status`` ``ok``,
``failed`` with a one-line ``error``, or ``lost`` when its worker died or the
study was stopped), its wall time and the worker that ran it::

    from cosim.study import Study
    st = Study("examples/oscillator.toml",
               parameters={"mass1.m": [0.5, 1.0, 2.0], "mass1.kc": {"distribution": "uniform",
                                                                     "low": 1.0, "high": 9.0}},
               metrics={"x1_max": "max(mass1.x)", "x2_rms": {"stat": "rms", "of": "mass2.x"}},
               samples=4, seed=1, overrides={"stop_time": 2.0, "master": "inprocess"})
    df = st.run()                  # a LocalCluster for the call; or st.run(client=Client(...))
    df = st.run_serial()           # the same runs one by one in this process

The package, one module per concern:

- :mod:`~cosim.study.spec`: the parameters (grid axes and distributions), the
  study file, the runs' values, the names checked against the system;
- :mod:`~cosim.study.metrics`: :class:`Metric`, one number per run;
- :mod:`~cosim.study.runs`: one run (:func:`run_point`) and the FMUs built
  once for all of them;
- :mod:`~cosim.study.runner`: the run process each Dask worker keeps for
  FMU-master runs (:func:`run_point_isolated`);
- :mod:`~cosim.study.cluster`: the Dask ``LocalCluster`` or remote scheduler;
- :mod:`~cosim.study.results`: the results table, its Parquet/CSV files and ``--resume``;
- :mod:`~cosim.study.plots`: ``cosim sweep --plot``;
- :mod:`~cosim.study.study`: :class:`Study`, which ties them together.
"""

# connect and dashboard_link are importable from here as before (cosim sweep uses them), outside __all__ as before
from cosim.study.cluster import connect, dashboard_link, local_cluster  # noqa: F401
from cosim.study.metrics import Metric
from cosim.study.plots import plot_results
from cosim.study.runner import run_point_isolated, run_process, stop_run_process
from cosim.study.runs import run_point
from cosim.study.spec import DISTRIBUTIONS, STATS, SYSTEM_KEYS, Axis, Distribution, StudyError, run_id
from cosim.study.study import Study

__all__ = ["Study", "StudyError", "Metric", "Axis", "Distribution", "STATS", "DISTRIBUTIONS", "SYSTEM_KEYS",
           "run_point", "run_point_isolated", "run_process", "stop_run_process", "run_id", "plot_results",
           "local_cluster"]
