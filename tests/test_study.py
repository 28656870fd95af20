"""Parameter studies on Dask (cosim.study, cosim sweep): same numbers as one-by-one runs, failures
as rows, resume, one-line errors. Clusters are on 127.0.0.1 and closed by the fixtures."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
pd = pytest.importorskip("pandas")
pq = pytest.importorskip("pyarrow.parquet")

from cosim.cli.main import main  # noqa: E402
from cosim.study import Metric, Study, plot_results, run_id  # noqa: E402
from cosim.system.system import System  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
OSC = ROOT / "examples" / "oscillator.toml"
MASSES = [0.5, 1.0, 2.0, 3.0]
METRICS = {"x1_max": "max(mass1.x)", "x2_rms": {"stat": "rms", "of": "mass2.x"},
           "x2_final": "final(mass2.x)", "t_hot": "time_above(mass2.x, 0.01)"}


def _study(masses, master="fmu") -> Study:
    return Study(OSC, parameters={"mass1.m": masses}, metrics=METRICS,
                 overrides={"stop_time": 0.5, "master": master}, name="osc")


def _one_by_one(m: float, master: str = "fmu") -> dict[str, float]:
    """The same run without the study code: build, run, reduce with numpy."""
    s = System.from_toml(OSC)
    s.stop_time = 0.5
    s.components["mass1"].parameters["m"] = m
    with s.build(master=master) as ex:
        r = ex.run()
    x1, x2 = r.column("mass1.x"), r.column("mass2.x")
    t = r.time
    return {"x1_max": float(x1.max()), "x2_rms": float(np.sqrt(np.mean(x2 * x2))), "x2_final": float(x2[-1]),
            "t_hot": float(np.sum(np.diff(t)[np.abs(x2[:-1]) > 0.01]))}


def _assert_bit_for_bit(df, masses):
    for m in masses:
        row = df[df["mass1.m"] == m].iloc[0]
        assert row["status"] == "ok", row["error"]
        ref = _one_by_one(m)
        for k, v in ref.items():
            assert row[k] == v, (m, k, row[k], v)  # exactly, not approximately


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def external(tmp_path_factory):
    """A scheduler and one worker started as separate processes on 127.0.0.1 (stopped afterwards)."""
    tmp = tmp_path_factory.mktemp("dask")
    sched_file = tmp / "scheduler.json"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    py = sys.executable
    procs = [subprocess.Popen([py, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert sched_file.exists(), "the scheduler did not start"
        procs.append(subprocess.Popen([py, "-m", "distributed.cli.dask_worker", "--scheduler-file", str(sched_file),
                                       "--nthreads", "1", "--nworkers", "1", "--host", "127.0.0.1",
                                       "--no-dashboard", "--memory-limit", "0"],
                                      env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        address = json.loads(sched_file.read_text())["address"]
        with Client(address, timeout=30) as c:
            c.wait_for_workers(1, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_local_cluster_of_two_workers_equals_one_by_one_runs_and_a_failure_is_a_row():
    from distributed import Client

    from cosim.study import local_cluster

    st = _study(MASSES[:3] + [-1.0])
    with local_cluster(2) as cluster, Client(cluster) as client:
        df = st.run(client=client, progress=False)
    assert list(df["mass1.m"]) == MASSES[:3] + [-1.0]
    bad = df[df["mass1.m"] == -1.0].iloc[0]
    assert bad["status"] == "failed" and "mass1.m = -1.0" in bad["error"] and "\n" not in bad["error"]
    assert np.isnan(bad["x1_max"])
    assert len(set(df["worker"])) == 2  # both workers ran something
    _assert_bit_for_bit(df[df["status"] == "ok"], MASSES[:3])


def test_external_scheduler_and_worker_processes_equal_one_by_one_runs(external):
    from distributed import Client

    with Client(external, timeout=30) as client:
        df = _study(MASSES).run(client=client, progress=False)
    assert (df["status"] == "ok").all()
    _assert_bit_for_bit(df, MASSES)


def _write_study(path: Path, body: str) -> Path:
    path.write_text('[study]\nname = "osc"\n[system]\nstop_time = 0.5\nmaster = "inprocess"\n' + body)
    return path


def test_cli_resume_runs_only_the_missing_rows(external, tmp_path, capsys):
    st = _write_study(tmp_path / "s.toml", '[parameters]\n"mass1.m" = [0.5, 1.0, 2.0, 3.0]\n'
                      '[metrics]\nx1_max = "max(mass1.x)"\n')
    out = tmp_path / "r.parquet"
    args = ["sweep", str(OSC), "--study", str(st), "--scheduler", external, "--out", str(out), "--quiet"]
    assert main(args) == 0
    full = pq.read_table(out)
    # a study stopped after two runs: keep two rows of the file (with its study fingerprint)
    pq.write_table(full.slice(0, 2), out)
    capsys.readouterr()
    assert main(args) == 2  # not without --resume
    assert "exists: pass --resume" in capsys.readouterr().err
    assert main(args + ["--resume", "--csv", str(tmp_path / "r.csv")]) == 0
    said = capsys.readouterr().out
    assert "2 runs (2 ok, 0 failed, 0 lost)" in said and "2 already done" in said, said
    again = pq.read_table(out).to_pandas()
    before = full.to_pandas()
    assert list(again["run_id"]) == list(before["run_id"])
    # the two kept rows are untouched (same wall time and worker), the other two were run again
    assert list(again["wall_s"][:2]) == list(before["wall_s"][:2])
    assert list(again["x1_max"]) == list(before["x1_max"])
    assert len(pd.read_csv(tmp_path / "r.csv")) == 4
    # another study into the same file is refused
    st2 = _write_study(tmp_path / "s2.toml", '[parameters]\n"mass1.m" = [0.5]\n[metrics]\nx = "min(mass1.x)"\n')
    assert main(["sweep", str(OSC), "--study", str(st2), "--scheduler", external, "--out", str(out),
                 "--resume"]) == 2
    assert "written by another study" in capsys.readouterr().err


@pytest.mark.parametrize("body, expect", [
    ('[parameters]\n"mass1.mass" = [1.0]\n[metrics]\nx = "max(mass1.x)"\n', "unknown parameter 'mass'"),
    ('[parameters]\n"mass3.m" = [1.0]\n[metrics]\nx = "max(mass1.x)"\n', "unknown component 'mass3'"),
    ('[parameters]\n"mass1.m" = { start = 1.0, stop = 2.0, num = 0 }\n[metrics]\nx = "max(mass1.x)"\n',
     "empty range"),
    ('[parameters]\n"mass1.m" = []\n[metrics]\nx = "max(mass1.x)"\n', "empty list"),
    ('[parameters]\n"mass1.m" = [1.0]\n[metrics]\nx = "maximum(mass1.x)"\n', "unknown metric 'maximum'"),
    ('[parameters]\n"mass1.m" = [1.0]\n[metrics]\nx = "max(mass1.speed)"\n', "no variable 'speed'"),
    ('[study]\nsamples = 4\n[parameters]\n"mass1.m" = { distribution = "gamma", k = 1.0 }\n[metrics]\n'
     'x = "max(mass1.x)"\n', "unknown distribution 'gamma'"),
])
def test_bad_study_files_get_one_line_errors(tmp_path, capsys, body, expect):
    st = tmp_path / "bad.toml"
    st.write_text(body)
    assert main(["sweep", str(OSC), "--study", str(st), "--out", str(tmp_path / "r.parquet")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cosim: error: ") and err.count("\n") == 1 and expect in err, err
    assert not (tmp_path / "r.parquet").exists()


def test_unreachable_scheduler_is_one_line_with_its_address(tmp_path, capsys):
    st = _write_study(tmp_path / "s.toml", '[parameters]\n"mass1.m" = [1.0]\n[metrics]\nx = "max(mass1.x)"\n')
    address = f"tcp://127.0.0.1:{_free_port()}"
    assert main(["sweep", str(OSC), "--study", str(st), "--scheduler", address, "--connect-timeout", "1",
                 "--out", str(tmp_path / "r.parquet")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"cannot reach the Dask scheduler at {address}" in err, err


def test_points_grid_and_samples_are_reproducible():
    st = Study(OSC, parameters={"mass1.m": {"start": 1.0, "stop": 100.0, "num": 3, "scale": "log"},
                                "mass1.kc": {"distribution": "uniform", "low": 1.0, "high": 9.0},
                                "mass2.c": {"distribution": "lognormal", "mean": -1.0, "sigma": 0.5}},
               metrics={"x": "max(mass1.x)"}, samples=5, seed=3, sampling="latin_hypercube")
    pts = st.points()
    assert len(pts) == 15 and [p["mass1.m"] for p in pts[::5]] == [1.0, 10.0, 100.0]
    kc = sorted(p["mass1.kc"] for p in pts[:5])  # Latin hypercube: one sample per fifth of the range
    assert [int((v - 1.0) / 8.0 * 5) for v in kc] == [0, 1, 2, 3, 4]
    assert pts == st.points() and all(p["mass2.c"] > 0 for p in pts)
    assert run_id({"b": 2.0, "a": 1}) == run_id({"a": 1, "b": 2.0}) == "75d040193691ee02"
    mc = Study(OSC, parameters={"mass1.kc": {"distribution": "normal", "mean": 5.0, "std": 1.0}},
               metrics={"x": "max(mass1.x)"}, samples=64, seed=1)
    v = np.array([p["mass1.kc"] for p in mc.points()])
    assert abs(v.mean() - 5.0) < 0.4 and 0.7 < v.std() < 1.3


def test_metrics_reduce_vector_ports_by_their_max_norm():
    class R:
        columns = ["a.v[1]", "a.v[2]", "a.s"]
        time = np.array([0.0, 1.0, 2.0, 3.0])
        values = np.array([[1.0, -3.0, 0.0], [2.0, 0.5, 5.0], [-0.5, 0.0, -1.0], [0.0, 4.0, 2.0]])

    assert Metric.parse("m", "max(a.v)").compute(R) == 4.0
    assert Metric.parse("m", "min(a.v)").compute(R) == 0.5
    assert Metric.parse("m", "final(a.v[1])").compute(R) == 0.0
    assert Metric.parse("m", "min(a.s)").compute(R) == -1.0  # a scalar keeps its sign
    assert Metric.parse("m", "time_above(a.s, 1.0)").compute(R) == 1.0
    assert Metric.parse("m", "mean(a.s)").compute(R) == 1.5
    assert Metric.parse("m", {"function": "numpy:size"}).function == "numpy:size"


def test_plots_or_a_one_line_error_without_matplotlib(tmp_path, capsys, monkeypatch):
    st = _study([0.5, 1.0], master="inprocess")
    df = st.run_serial(progress=False)
    if pytest.importorskip("matplotlib"):
        from matplotlib.figure import Figure

        labels, save = {}, Figure.savefig

        def keep_labels(fig, path, *a, **kw):  # the axes' labels of each file, as drawn
            labels[Path(path).name] = (fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel())
            return save(fig, path, *a, **kw)

        monkeypatch.setattr(Figure, "savefig", keep_labels)
        files = plot_results(df, st, tmp_path / "plots")
        monkeypatch.undo()
        assert sorted(f.name for f in files) == sorted(f"{m}_vs_mass1.m.png" for m in METRICS)
        # every axis carries its unit: the parameter's port (kg), the metric's variable (m), s for time_above
        assert st.units == {"mass1.m": "kg", "x1_max": "m", "x2_rms": "m", "x2_final": "m", "t_hot": "s"}
        assert {xl for xl, _ in labels.values()} == {"mass1.m (kg)"}
        for m in ("x1_max", "x2_rms", "x2_final"):
            unit = labels[f"{m}_vs_mass1.m.png"][1].removeprefix(f"{m} (").removesuffix(")")
            assert unit in ("m", "mm", "µm"), labels  # the oscillator's 0.1 m swing: m or a prefix of it
        assert labels["t_hot_vs_mass1.m.png"][1] in ("t_hot (s)", "t_hot (ms)")
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    s = _write_study(tmp_path / "s.toml", '[parameters]\n"mass1.m" = [1.0]\n[metrics]\nx = "max(mass1.x)"\n')
    assert main(["sweep", str(OSC), "--study", str(s), "--out", str(tmp_path / "r.parquet"),
                 "--plot", str(tmp_path / "p")]) == 2
    assert "--plot needs matplotlib" in capsys.readouterr().err


def test_the_progress_line_ends_on_every_run_done():
    import io

    from cosim.study.results import Progress

    out = io.StringIO()
    bar = Progress(8, stream=out, enabled=True)
    for k in range(1, 9):  # faster than the redraw interval: the 8th would have been skipped
        bar.update(k, 0, 8 - k)
    bar.close()
    frames = out.getvalue().split("\r")
    assert frames[-1].startswith("[" + "#" * 30 + "] 8/8 completed (0 failed), 0 running"), frames
