"""The application's Rerun layouts: orbit, slew and paper views, display units, deformation scale.

Checks are against the raw ports the same recording holds (the converted copies must be
the raw values in the stated unit), against geometry (the umbra on the orbit path), and
against the definition of the automatic deformation scale.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, strategies as st

from cosim.cli.main import main
from cosim.observers.rrd import read_entities, read_scalars
from cosim.registry import registry
from cosim.system.system import System
from hooptruss.orbit_view import OrbitScene
from hooptruss.panels import Panels, wrap_angle
from hooptruss.truss_view import DRAWN_FRACTION, TrussView, nice_scale

ROOT = Path(__file__).resolve().parent.parent
EX = ROOT / "examples"


def _run(tmp_path: Path, system: Path, stop: float, *extra: str) -> Path:
    out = tmp_path / f"{system.stem}.rrd"
    assert main(["run", str(system), "--master", "inprocess", "--stop-time", repr(stop), "--quiet",
                 "--rrd", str(out), *extra]) == 0
    return out


PREFIX = {"": 1.0, "m": 1e3, "µ": 1e6, "n": 1e9, "p": 1e12}


def _names(ents: dict, entity: str) -> list[str]:
    for b in ents[entity]:
        if "SeriesLines:names" in b.schema.names:
            return b.column("SeriesLines:names").to_pylist()[0]
    raise AssertionError(f"{entity}: no series names")


def _factor(ents: dict, entity: str, base: str) -> float:
    """The factor from ``base`` to the unit the series names state (``roll (µdeg)`` -> 1e6)."""
    units = {n[n.rindex("(") + 1:-1] for n in _names(ents, entity)}
    assert len(units) == 1, units
    unit = units.pop()
    if unit.startswith("×1e"):  # a unit that takes no prefix: a power of ten
        return 10.0 ** -int(unit[2:].split()[0][1:])
    assert unit.endswith(base) and unit[:-len(base)] in PREFIX, (entity, unit, base)
    return PREFIX[unit[:-len(base)]]


def _readable(values: np.ndarray) -> bool:
    """The display rule: the largest magnitude in [1, 1000), or above it in the base unit."""
    big = float(np.max(np.abs(values)))
    return big == 0.0 or big >= 1.0 - 1e-12


def _at(sc: dict, entity: str, t: np.ndarray) -> np.ndarray:
    """Values of a scalar entity at the times ``t`` (ns): the recorded rows, each once."""
    tt, v = sc[entity]
    assert np.all(np.diff(t) > 0) and len(t) == len(tt), f"{entity}: {len(t)} panel rows for {len(tt)} rows"
    idx = np.searchsorted(tt, t)
    assert np.array_equal(tt[idx], t), entity
    return v[idx]


@given(st.floats(1e-12, 1e3), st.floats(1e-2, 1e3))
def test_nice_scale_draws_the_largest_displacement_near_the_stated_fraction(largest, span):
    s = nice_scale(largest, span)
    assert s is not None
    mantissa = s / 10.0 ** math.floor(math.log10(s) + 1e-12)
    assert min(abs(mantissa - m) for m in (1.0, 2.0, 5.0)) < 1e-9
    drawn = s * largest / span
    assert 0.4 * DRAWN_FRACTION * (1 - 1e-12) <= drawn <= DRAWN_FRACTION * (1 + 1e-12)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_nice_scale_of_no_or_bad_displacement_is_none(bad):
    assert nice_scale(bad, 10.0) is None


def test_the_application_declares_a_layout_per_scenario():
    def kinds(path: Path) -> set[str]:
        return {type(e).__name__ for e in registry.extras_for(System.from_toml(path))}

    assert {"OrbitScene", "TrussView", "ClassTemperatures", "OrbitPanels"} <= kinds(EX / "orbit" / "eclipse.toml")
    assert {"OrbitScene", "TrussView", "SlewPanels"} <= kinds(EX / "orbit" / "slew.toml")
    assert "OrbitPanels" not in kinds(EX / "orbit" / "slew.toml")
    assert {"TrussView", "ClassTemperatures", "PaperPanels"} <= kinds(EX / "paper" / "paper.toml")
    # a system the application does not know keeps the recorder's default (a view per port)
    assert kinds(EX / "oscillator.toml") == set()


def test_orbit_panels_are_the_raw_ports_in_display_units(tmp_path):
    rrd = _run(tmp_path, EX / "orbit" / "eclipse.toml", 60.0)
    sc = read_scalars(rrd)
    ents = read_entities(rrd)
    for e in ("/orbit3d/earth", "/orbit3d/path", "/orbit3d/sun", "/orbit3d/umbra", "/orbit3d/spacecraft",
              "/world/spacecraft/truss/beams", "/legend"):
        assert e in ents, e
    t, err = sc["panels/att_err/pitch"]
    euler = _at(sc, "attitude/euler", t)
    cmd = np.array(System.from_toml(EX / "orbit" / "eclipse.toml").components["controller"].parameters["euler_cmd"])
    f = _factor(ents, "/panels/att_err/pitch", "deg")
    assert np.allclose(err[:, 0], f * np.degrees(wrap_angle(euler[:, 1] - cmd[1])), rtol=1e-12, atol=1e-12)
    for entity, raw, base, cut in (("rate", "attitude/w", "rad/s", slice(None)),
                                   ("T_env", "orbit/T_env", "N m", slice(None)),
                                   ("node25", "structure/u_nodes", "m", slice(72, 75)),
                                   ("torque/Tc", "controller/Tc", "N m", slice(None))):
        t, v = sc[f"panels/{entity}"]
        assert np.allclose(v, _factor(ents, f"/panels/{entity}", base) * _at(sc, raw, t)[:, cut]), entity
    assert _factor(ents, "/panels/rate", "rad/s") == 1e9  # from the static start: nano-radians per second
    assert _factor(ents, "/panels/node25", "m") == 1e6   # displacements of micrometres
    tb, beams = sc["panels/T_beams"]
    raw = _at(sc, "thermal/T_mean", tb)
    assert np.allclose(beams, np.column_stack([raw.max(1), raw.mean(1), raw.min(1)]))
    assert _names(ents, "/panels/T_beams") == ["max (K)", "mean (K)", "min (K)"]
    assert np.allclose(sc["panels/wheel_h/capacity"][1], [12.0, -12.0])  # shares the wheels' unit, N m s
    assert _names(ents, "/panels/wheel_h/capacity") == ["+capacity (N m s)", "-capacity (N m s)"]


def test_orbit_scene_path_is_the_orbit_and_crosses_the_umbra():
    s = System.from_toml(EX / "orbit" / "eclipse.toml")
    scene = next(e for e in registry.extras_for(s) if isinstance(e, OrbitScene))
    r = np.linalg.norm(scene.path, axis=1)
    assert np.allclose(r, 6378137.0 + 685e3, rtol=1e-12)
    # beta = 0: the orbit passes behind the Earth; the umbra is the points on the night side
    # within one Earth radius of the sun line
    behind = (scene.path @ scene.sun < 0) & (np.linalg.norm(np.cross(scene.path, scene.sun), axis=1) < 6.3e6)
    assert behind.any() and np.all(scene.lit[behind] < 1e-9)
    assert np.all(scene.lit[scene.path @ scene.sun > 0] == 1.0)


def test_slew_panels_track_the_guidance_command(tmp_path):
    rrd = _run(tmp_path, EX / "orbit" / "slew.toml", 20.0)
    sc = read_scalars(rrd)
    t, cmd = sc["panels/track_yaw/command"]
    raw_cmd = _at(sc, "command/euler_cmd", t)
    ents0 = read_entities(rrd)
    f0 = _factor(ents0, "/panels/track_yaw/command", "deg")
    assert np.allclose(cmd[:, 0], f0 * np.degrees(wrap_angle(raw_cmd[:, 2])))
    ents = read_entities(rrd)
    assert _factor(ents, "/panels/track_yaw/command", "deg") == _factor(ents, "/panels/track_yaw/spacecraft", "deg")
    cmd = cmd / _factor(ents, "/panels/track_yaw/command", "deg")
    te, err = sc["panels/track_err"]
    exp = np.degrees(wrap_angle(_at(sc, "attitude/euler", te) - _at(sc, "command/euler_cmd", te)))
    assert np.allclose(err, _factor(ents, "/panels/track_err", "deg") * exp, atol=1e-12)
    assert _readable(err)
    assert np.ptp(cmd) > 0  # the command moves within 20 s
    f = _factor(ents, "/panels/wheel_T/T", "N m")
    assert np.allclose(sc["panels/wheel_T/T"][1], f * _at(sc, "wheels/T_body", sc["panels/wheel_T/T"][0]))


def _last_positions(ents: dict, entity: str) -> dict[int, np.ndarray]:
    """The positions logged last at each time (a later log at the same time replaces an earlier one)."""
    out: dict[int, np.ndarray] = {}
    for b in ents[entity]:
        if "sim_time" not in b.schema.names:
            continue
        ts = b.column("sim_time").cast("int64").to_numpy()
        pos = b.column("Points3D:positions").to_pylist()
        for t, p in zip(ts, pos):
            out[int(t)] = np.array(p, dtype=float)
    return out


def test_deformation_is_drawn_at_the_final_automatic_scale(tmp_path):
    rrd = _run(tmp_path, EX / "paper" / "paper.toml", 0.3)
    ents, sc = read_entities(rrd), read_scalars(rrd)
    t, u = sc["structure/u_nodes"]
    tv = TrussView("structure", "attitude", {})
    largest = float(np.linalg.norm(u.reshape(len(t), -1, 3), axis=2).max())
    scale = nice_scale(largest, tv.span)
    pos = _last_positions(ents, "/world/spacecraft/truss/nodes")
    frames = sorted(k for k in pos if k > 0)
    assert len(frames) >= 5
    for k in frames:
        uk = u[np.searchsorted(t, k)].reshape(-1, 3)
        assert np.allclose(pos[k], tv.base + scale * uk, rtol=0, atol=1e-5), k
    drawn = scale * largest / tv.span
    assert 0.4 * DRAWN_FRACTION <= drawn <= DRAWN_FRACTION


def test_a_given_deformation_scale_is_used_and_bad_ones_are_refused(tmp_path, capsys):
    rrd = _run(tmp_path, EX / "paper" / "paper.toml", 0.1, "--deformation-scale", "1e3")
    ents, sc = read_entities(rrd), read_scalars(rrd)
    t, u = sc["structure/u_nodes"]
    base = TrussView("structure", "attitude", {}).base
    pos = _last_positions(ents, "/world/spacecraft/truss/nodes")
    k = max(pos)
    assert np.allclose(pos[k], base + 1e3 * u[np.searchsorted(t, k)].reshape(-1, 3), atol=1e-5)
    for bad in ("0", "-2", "nan", "inf", "x", "1e306"):
        with pytest.raises(SystemExit):
            main(["run", str(EX / "paper" / "paper.toml"), "--deformation-scale", bad, "--rrd",
                  str(tmp_path / "b.rrd")])
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--deformation-scale" in err[0] and "finite number > 0 and at most 1e+15" in err[0], err


def test_paper_panels_are_in_units_that_make_the_numbers_readable(tmp_path):
    """The paper's physical model turns the hub by nano-degrees: the display unit follows the values."""
    rrd = _run(tmp_path, EX / "paper" / "paper.toml", 0.05)
    sc, ents = read_scalars(rrd), read_entities(rrd)
    factors = {ax: _factor(ents, f"/panels/attitude/{ax}", "deg") for ax in ("roll", "pitch", "yaw")}
    assert len(set(factors.values())) == 1  # one unit for the three axes
    for j, ax in enumerate(("roll", "pitch", "yaw")):
        t, v = sc[f"panels/attitude/{ax}"]
        assert np.allclose(v[:, 0], factors[ax] * np.degrees(_at(sc, "attitude/euler", t)[:, j]))
    big = max(np.abs(sc[f"panels/attitude/{ax}"][1]).max() for ax in factors)
    assert 1.0 <= big < 1000.0
    t, tc = sc["panels/torque/y"]
    assert np.allclose(tc[:, 0], _factor(ents, "/panels/torque/y", "N m") * _at(sc, "controller/Tc", t)[:, 1])
    assert np.allclose(sc["panels/torque_limit/limit"][1], [30.0, -30.0])  # the limit is in mN m
    t, n9 = sc["panels/node9"]
    assert np.allclose(n9, _factor(ents, "/panels/node9", "m") * _at(sc, "structure/u_nodes", t)[:, 24:27])
    assert 1.0 <= np.abs(n9).max() < 1000.0



class _Stream:
    """A stand-in for rerun's RecordingStream: what was logged and sent, in order."""

    def __init__(self):
        self.logged, self.sent = [], []

    def log(self, entity, obj, static=False):
        self.logged.append((entity, obj))

    def send_columns(self, entity, indexes, columns):
        self.sent.append((entity, len(self.sent)))


class _Recorder:
    def __init__(self, path):
        self.path, self.rec = path, _Stream()


class _One(Panels):
    def setup(self, rec, run=None):
        self.start(rec)
        self.add("p/x", ["x ({u})"], lambda b: b[:, :1], unit="m")


def _names_logged(stream, entity):
    return [o.names.as_arrow_array().to_pylist() for e, o in stream.logged if e == entity]


def test_live_panels_send_zeros_at_once_and_fix_the_unit_at_the_first_value():
    p, r = _One(), _Recorder(path=None)  # no file: a live viewer
    p.setup(r)
    t = np.arange(3, dtype=np.int64)
    p.rows(t, np.zeros((3, 1)))
    assert [e for e, _ in r.rec.sent] == ["p/x"] and p.unit("p/x") == "m" and not p.views_changed
    p.rows(t + 3, np.full((3, 1), 2e-6))
    assert p.unit("p/x") == "µm" and p.views_changed  # the recorder sends the blueprint again
    assert len(r.rec.sent) == 2 and _names_logged(r.rec, "p/x")[-1] == ["x (µm)"]
    p.views_changed = False
    p.rows(t + 6, np.full((3, 1), 5e-3))  # a later larger value keeps the unit fixed live
    assert p.unit("p/x") == "µm" and not p.views_changed and len(r.rec.sent) == 3


def test_file_panels_hold_to_the_end_or_to_the_row_limit(monkeypatch, tmp_path):
    import hooptruss.panels as panels

    p, r = _One(), _Recorder(path=tmp_path / "x.rrd")
    p.setup(r)
    t = np.arange(4, dtype=np.int64)
    p.rows(t, np.full((4, 1), 3e-9))
    p.rows(t + 4, np.full((4, 1), 4e-3))
    assert r.rec.sent == [] and p.unit("p/x") == "m"
    assert p.finish() and p.unit("p/x") == "mm" and len(r.rec.sent) == 1  # the whole run's unit, one send
    monkeypatch.setattr(panels, "MAX_HELD_ROWS", 6)
    p, r = _One(), _Recorder(path=tmp_path / "y.rrd")
    p.setup(r)
    p.rows(t, np.full((4, 1), 3e-9))
    assert r.rec.sent == []
    p.rows(t + 4, np.full((4, 1), 3e-9))  # 8 rows held > 6: units fixed from them, all sent
    assert p.unit("p/x") == "nm" and len(r.rec.sent) == 1
    p.rows(t + 8, np.full((4, 1), 1.0))
    p.finish()
    assert p.unit("p/x") == "nm" and len(r.rec.sent) == 2


def test_a_failing_extra_at_the_end_keeps_the_others_and_is_named(tmp_path):
    from cosim.errors import CosimError
    from cosim.observers.rerun import RerunRecorder

    class Failing:
        def setup(self, recorder, run):
            pass

        def rows(self, times_ns, block):
            pass

        def views(self):
            return []

        def finish(self):
            raise ValueError("boom at the end")

    s = System.from_toml(EX / "paper" / "paper.toml")
    s.stop_time = 0.02
    out = tmp_path / "p.rrd"
    rec = RerunRecorder(path=out, extras=[Failing(), *registry.extras_for(s)])
    with pytest.raises((CosimError, ValueError), match="boom at the end"):
        with s.build("inprocess", observers=[rec]) as ex:
            ex.run()
    sc = read_scalars(out)
    assert len(sc["panels/attitude/roll"][0]) == len(sc["attitude/euler"][0])  # the held copies were sent


@pytest.mark.parametrize("drop", [("wheels",), ("controller", "wheels"), ("structure",), ("thermal", "structure")])
def test_orbit_layout_without_some_members_still_records(tmp_path, drop):
    s = System.from_toml(EX / "orbit" / "eclipse.toml")
    for name in drop:
        del s.components[name]
    s.connections = [c for c in s.connections if c.source.split(".")[0] not in drop
                     and c.target.split(".")[0] not in drop]
    s.order = [n for n in (s.order or []) if n not in drop] or None
    if "hold" in s.algorithm_options:   # the links the scenario holds (its [algorithm] table)
        s.algorithm_options["hold"] = [h for h in s.algorithm_options["hold"] if h.split(".")[0] not in drop]
    s.stop_time = 2.0
    from cosim.observers.rerun import RerunRecorder

    out = tmp_path / "o.rrd"
    with s.build("inprocess", observers=[RerunRecorder(path=out, extras=registry.extras_for(s))]) as ex:
        ex.run()
    assert "panels/rate" in read_scalars(out)
