"""Step-size control (cosim/algorithms/step_control.py) on the split two-mass oscillator and a table source.

The oscillator (components/oscillator.py) steps each mass exactly for a held input, so every
error is coupling error, and :func:`components.oscillator.two_mass_exact` is the answer. The
extrapolation estimate of a step is ``O(H)`` (the change of a held value over the step), the
scheme is first order, so steps ``H ~ tol`` give a global error ``~ tol`` (slope 1 in log-log).
Rejected steps are rolled back through the step plan's snapshots: a run with rejections equals,
bit for bit, the steps it accepted replayed without any.
"""

from __future__ import annotations

import numpy as np
import pytest

from components.oscillator import two_mass_exact
from cosim.algorithms import ALGORITHMS, Algorithm
from cosim.algorithms.step_control import StepControl
from cosim.errors import ConfigurationError
from cosim.slaves.inprocess import InProcessSlave
from cosim.system.system import System

# masses, wall springs, dampers and the coupling spring; both masses moving at t = 0
P = dict(m1=1.0, k1=1.0, c1=0.0, m2=2.0, k2=3.0, c2=0.0, kc=1.5)
Y0 = np.array([0.1, 0.2, -0.05, 0.1])


def oscillator(algorithm, h: float = 1e-4, stop: float = 2.0, start: float = 0.0) -> System:
    """The two masses, each taking the other's position."""
    s = System(start_time=start, stop_time=stop, macro_step=h, algorithm=algorithm)
    s.add("a", model="CoupledMass", parameters={"m": P["m1"], "k": P["k1"], "kc": P["kc"], "x0": Y0[0],
                                                 "v0": Y0[1]})
    s.add("b", model="CoupledMass", parameters={"m": P["m2"], "k": P["k2"], "kc": P["kc"], "x0": Y0[2],
                                                 "v0": Y0[3]})
    s.connect("a.x", "b.x_other")
    s.connect("b.x", "a.x_other")
    return s


def run(system: System, master: str = "inprocess"):
    with system.build(master) as ex:
        return ex.run()


def exact_error(r, t0: float = 0.0) -> float:
    """Largest position error against the closed form, over the initial amplitude."""
    y = two_mass_exact(r.time - t0, *P.values(), Y0)
    return max(np.abs(r.column("a.x") - y[:, 0]).max(), np.abs(r.column("b.x") - y[:, 2]).max()) / Y0[0]


class Replay(Algorithm):
    """Gauss-Seidel steps ending at the given base steps, without snapshots or estimates."""

    name = "replay"

    def __init__(self, ends, order=None):
        super().__init__(order)
        self.ends = [int(e) for e in ends]

    def start(self, plan):
        plan.transfer_all()
        ends = iter(self.ends)

        def macro(n):
            m = next(ends)
            for s in plan.slaves:
                if s.transfer is not None:
                    s.transfer()
                s.advance(n, m - n)
            plan.publish(m)
            return m
        return macro


def steps_of(r, h: float, t0: float = 0.0) -> np.ndarray:
    """The base step of every recorded row."""
    return np.rint((r.time - t0) / h).astype(int)


def test_error_against_the_exact_solution_scales_with_the_tolerance():
    """tol 1e-1, 1e-2, 1e-3: the error against the closed form falls with slope 1 (measured 0.99-1.0)."""
    tols = [1e-1, 1e-2, 1e-3]
    results = [run(oscillator(StepControl(tolerance=t))) for t in tols]
    errs = [exact_error(r) for r in results]
    slope = np.polyfit(np.log10(tols), np.log10(errs), 1)[0]
    assert 0.85 <= slope <= 1.15, (errs, slope)
    for r in results:
        # the run ends at the stop time and chooses its steps: they vary and stay above the base step
        assert r.time[-1] == 2.0 and r.stats["accepted"] == len(r.time) - 1
        assert r.stats["max_step_s"] > 10 * r.stats["min_step_s"]
    # finer tolerance, more and shorter steps
    assert [r.stats["accepted"] for r in results] == sorted(r.stats["accepted"] for r in results)
    assert results[0].stats["max_step_s"] > results[-1].stats["max_step_s"]


def test_step_doubling_estimates_the_local_error_of_the_step_it_keeps():
    """One step of H against two of H/2 from the exact initial state: the estimate tracks the true
    local error of the two half steps (same power of H, ratio near 1; Richardson)."""
    est, true = [], []
    for H in (0.1, 0.05, 0.025):
        r = run(oscillator(StepControl(tolerance=1.0, error_estimate="doubling", min_step=H, initial_step=H),
                           h=H / 2, stop=H))
        y = two_mass_exact(r.time, *P.values(), Y0)[-1]
        a, b = r.column("a.x")[-1], r.column("b.x")[-1]
        # the estimate's scale: each coupling's largest magnitude over the step
        true.append(max(abs(a - y[0]) / max(abs(Y0[0]), abs(a)), abs(b - y[2]) / max(abs(Y0[2]), abs(b))))
        est.append(r.stats["max_error"])
        assert r.stats["accepted"] == 1 and r.stats["rejected"] == 0
    ratio = np.array(est) / np.array(true)
    assert np.all((0.7 < ratio) & (ratio < 1.5)), ratio
    p_est = np.log2(est[0] / est[1]), np.log2(est[1] / est[2])
    p_true = np.log2(true[0] / true[1]), np.log2(true[1] / true[2])
    assert np.allclose(p_est, p_true, atol=0.15), (p_est, p_true)


def test_doubling_run_meets_its_tolerance_and_refines_with_it():
    """A whole run with step doubling: every estimate at most the tolerance, error falling with it."""
    errs = []
    for tol in (1e-2, 1e-4):
        r = run(oscillator(StepControl(tolerance=tol, error_estimate="doubling")))
        assert r.stats["max_error"] <= tol and r.stats["below_tolerance_at_min_step"] == 0
        assert r.stats["min_step_s"] >= 2e-4  # two base steps at least
        errs.append(exact_error(r))
    assert errs[1] < 0.5 * errs[0]


def test_step_grows_when_quiet_and_shrinks_at_a_step_of_the_input(tmp_path):
    """A damped mass driven by a table whose value jumps at t = 3 s: the step grows to max_step while
    the motion decays, falls to min_step at the jump (accepted there and counted) and grows again."""
    table = tmp_path / "u.csv"
    table.write_text("time,u\n0,0\n3,0\n3,0.05\n")
    h = 1e-3
    s = System(stop_time=6.0, macro_step=h,
               algorithm=StepControl(tolerance=1e-2, max_step=0.1, output_every=500))
    s.add("src", model="Table", parameters={"file": str(table)})
    s.add("a", model="CoupledMass", parameters={"c": 4.0, "k": 4.0, "x0": 0.1})
    s.add("b", model="CoupledMass", parameters={"c": 2.0})
    s.connect("src.u", "a.x_other")
    s.connect("a.x", "b.x_other")
    r = run(s)
    n = steps_of(r, h)
    k, ends = np.diff(n), n[1:]
    assert k[0] == 1 and k[ends <= 1000].max() < 40       # the initial motion: short steps
    assert k[ends <= 2900].max() == 100                   # grew to max_step while the motion decayed
    jump = int(np.searchsorted(ends, 3000))               # the step that brings the table's jump
    assert k[jump] == 1 and ends[jump] == 3000            # taken at the minimum step
    assert r.stats["below_tolerance_at_min_step"] == 1 and r.stats["rejected"] >= 3
    assert k[jump + 1:jump + 4].max() < 10                # short steps while the response starts
    assert k[ends > 4000].min() == 100                    # and long again once it has decayed
    assert set(range(0, 6001, 500)) <= set(n.tolist())    # the output grid is hit exactly


def test_time_grid_stays_integer_counts_of_the_base_step():
    """Every recorded time is t0 + n h with n an integer, for steps of many different lengths."""
    t0, h = 0.3, 1e-3
    r = run(oscillator(StepControl(tolerance=1e-2, output_every=7), h=h, start=t0, stop=t0 + 1.0), "inprocess")
    n = steps_of(r, h, t0)
    np.testing.assert_array_equal(r.time, t0 + n * h)
    assert len(set(np.diff(n).tolist())) > 3 and n[-1] == 1000
    assert set(range(0, 1001, 7)) <= set(n.tolist())
    assert exact_error(r, t0) < 0.1


@pytest.mark.parametrize("master", ["inprocess", "fmu"])
def test_rejected_steps_restore_every_slave_exactly(master):
    """A large first step and a tight tolerance force rejections; replaying only the accepted steps
    (no snapshot, no estimate) gives every recorded value bit for bit."""
    h = 1e-3
    r = run(oscillator(StepControl(tolerance=2e-3, initial_step=0.5), h=h, stop=1.0), master)
    assert r.stats["rejected"] >= 3
    n = steps_of(r, h)
    again = run(oscillator(Replay(n[1:]), h=h, stop=1.0), master)
    np.testing.assert_array_equal(again.time, r.time)
    np.testing.assert_array_equal(again.values, r.values)
    attempts = r.stats["accepted"] + r.stats["rejected"]
    assert r.calls["a"] == attempts and again.calls["a"] == r.stats["accepted"]


@pytest.mark.parametrize("estimate", ["extrapolation", "doubling"])
def test_fmu_master_equals_in_process_master_bit_for_bit(estimate):
    """The oscillator FMUs (FMU state get/set) under step control: the same steps and values."""
    alg = StepControl(tolerance=1e-3, error_estimate=estimate, initial_step=0.05)
    fmu = run(oscillator(alg, h=1e-3, stop=1.0), "fmu")
    ref = run(oscillator(alg, h=1e-3, stop=1.0), "inprocess")
    assert fmu.stats == ref.stats and fmu.stats["rejected"] > 0
    np.testing.assert_array_equal(fmu.time, ref.time)
    np.testing.assert_array_equal(fmu.values, ref.values)


def test_registered_by_name_and_holds_configuration_only():
    alg = StepControl(tolerance=1e-3)
    before = dict(vars(alg))
    r = run(oscillator(alg, h=1e-3, stop=0.2))
    assert vars(alg) == before and ALGORITHMS["step-control"] is StepControl
    s = oscillator("step-control", h=1e-3, stop=0.2)
    with s.build("inprocess") as ex:
        assert isinstance(ex.algorithm, StepControl)
        by_name = ex.run()
    assert by_name.stats["tolerance"] == 1e-6 and r.stats["tolerance"] == 1e-3
    assert {"accepted", "rejected", "below_tolerance_at_min_step", "min_step_s", "max_step_s"} <= set(r.stats)


@pytest.mark.parametrize("options, message", [
    ({"tolerance": 0.0}, "tolerance = 0.0: expected a finite number > 0"),
    ({"tolerance": float("nan")}, "tolerance = nan"),
    ({"safety": 1.5}, "safety = 1.5: expected a number in (0, 1]"),
    ({"grow_max": 0.5}, "grow_max = 0.5: expected a finite number >= 1"),
    ({"shrink_min": 1.0}, "shrink_min = 1.0: expected a number in (0, 1)"),
    ({"output_every": 0}, "output_every = 0: expected a whole number of base steps"),
    ({"output_every": 2.5}, "output_every = 2.5"),
    ({"output_every": True}, "output_every = True"),
    ({"min_step": -1.0}, "min_step = -1.0: expected a finite number of seconds > 0"),
    ({"min_step": 0.5, "max_step": 0.1}, "min_step = 0.5 s is more than max_step = 0.1 s"),
    ({"error_estimate": "richardson"}, "error_estimate = 'richardson': expected one of 'extrapolation', 'doubling'"),
])
def test_bad_options_are_one_line_errors(options, message):
    with pytest.raises(ConfigurationError) as e:
        StepControl(**options)
    assert message in str(e.value) and "\n" not in str(e.value) and str(e.value).startswith("step-control")


@pytest.mark.parametrize("options, message", [
    ({"min_step": 0.0015}, "min_step = 0.0015 s is not a whole number of base steps of 0.001 s"),
    ({"max_step": 0.0025}, "max_step = 0.0025 s is not a whole number of base steps of 0.001 s"),
    ({"initial_step": 0.2, "max_step": 0.1}, "initial_step = 0.2 s is outside [min_step, max_step]"),
    ({"error_estimate": "doubling", "min_step": 0.001}, "needs at least two"),
])
def test_times_that_do_not_fit_the_base_step_are_refused_at_start(options, message):
    with oscillator(StepControl(**options), h=1e-3, stop=0.1).build("inprocess") as ex:
        with pytest.raises(ConfigurationError) as e:
            ex.start()
    assert message in str(e.value) and "\n" not in str(e.value)


def test_multi_rate_members_are_refused():
    s2 = System(stop_time=0.1, macro_step=1e-3, algorithm=StepControl())
    s2.add("a", model="CoupledMass", parameters={"x0": 0.1})
    s2.add("b", model="CoupledMass", step_multiple=2)
    s2.connect("a.x", "b.x_other")
    s2.connect("b.x", "a.x_other")
    with s2.build("inprocess") as ex:
        with pytest.raises(ConfigurationError) as e:
            ex.start()
    assert "b (step_multiple = 2)" in str(e.value) and "set step_multiple = 1" in str(e.value)
    assert "\n" not in str(e.value)


def test_members_that_cannot_save_their_state_are_refused(monkeypatch):
    monkeypatch.setattr(InProcessSlave, "can_get_set_state", property(lambda self: self.name != "b"))
    with oscillator(StepControl(), h=1e-3, stop=0.1).build("inprocess") as ex:
        with pytest.raises(ConfigurationError) as e:
            ex.start()
    msg = str(e.value)
    assert msg.startswith("step-control: b cannot save and restore its state") and "\n" not in msg
