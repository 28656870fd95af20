"""Parameter studies and Monte Carlo runs of a system on Dask (``cosim sweep``)."""

from cosim.study.spec import (DISTRIBUTIONS, STATS, SYSTEM_KEYS, Axis, Distribution, Metric, Study, StudyError,
                              connect, dashboard_link, local_cluster, plot_results, run_id, run_point,
                              run_point_isolated, run_process, stop_run_process)

__all__ = ["Study", "StudyError", "Metric", "Axis", "Distribution", "STATS", "DISTRIBUTIONS", "SYSTEM_KEYS",
           "run_point", "run_point_isolated", "run_process", "stop_run_process", "run_id", "plot_results",
           "local_cluster"]
