"""`cosim reproduce` regenerates the numbers committed in docs/reproduction.json, and the
markdown report rendered from that JSON is deterministic.

Every numeric leaf of a regenerated section is compared with the committed one (keys missing
on either side, a different list length or a different non-numeric leaf fail). The fast
sections (modal, thermal, vibration, uncontrolled: 1-5 s each here) always run; 'controlled'
(~25 s) and 'cosim' (~40 s) are marked slow.

Tolerances (relative, per section; the longest matching path prefix wins):

* modal, vibration, thermal: 1e-9. Deterministic linear algebra (sparse assembly, eigsh plus
  a Rayleigh-Ritz refinement, matrix exponentials of fixed steps, closed forms): a rebuild on
  another BLAS moves these by round-off, ~1e-13 relative, not by 1e-9.
* thermal/fd_reference: 1e-4. The finite-volume reference is integrated by solve_ivp (BDF,
  rtol 1e-9) and these leaves are *differences* of two ~1 quantities (errors of ~1e-4), so the
  solver's 1e-9 tolerance becomes ~1e-5 of the leaf.
* uncontrolled, controlled, cosim: 1e-6. They involve the monolithic reference, solve_ivp
  DOP853 at rtol 1e-12 with adaptive steps; a different step sequence changes the
  trajectory at the 1e-12 level of the state, small components and extrema far more.

Entries of a numeric list are compared against the list's largest entry (``|a - b| <= rtol *
max|list|``): a small component of a vector (a mode's 3e-6 share, a 5e-9 deg roll peak beside
an 8e-6 deg pitch peak) is only as accurate as the vector. Leaves that are round-off by
construction (momentum drift at 1e-15, a class spread of 6e-14 K) are compared with an
absolute bound instead. Wall times (keys containing ``wall``) are not results and are skipped,
as is the coupling section's measured speed-up (:data:`MEASURED`).
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

import pytest

from hooptruss.reproduce import SECTIONS
from hooptruss.reproduce.driver import DEFAULT_JSON, render_markdown, run_sections

FAST_SECTIONS = ["modal", "thermal", "vibration", "uncontrolled"]
SLOW_SECTIONS = ["controlled", "cosim", "reduction", "orbit", "coupling"]

RTOL = {
    "modal": 1e-9,
    "reduction": 1e-6,   # monolithic reference runs (DOP853) beside linear algebra
    "vibration": 1e-9,
    "thermal": 1e-9,
    "thermal/fd_reference": 1e-4,
    "uncontrolled": 1e-6,
    "controlled": 1e-6,
    "cosim": 1e-6,
    "orbit": 1e-6,       # a fixed-step co-simulation (deterministic) after a relaxation to 1e-6 K
    # errors are differences from a DOP853 reference (rtol 1e-10): the smallest (~1e-8 relative)
    # carry the reference's ~1e-12 of the state
    "coupling": 1e-4,
}

#: Measured, not computed: an elapsed-time ratio (like the ``wall`` keys, skipped).
MEASURED = {"coupling/orbit_speedup_vs_gs_0.1s"}

#: Leaves that are round-off: compared as |a - b| <= this (absolute, in the leaf's unit).
ROUND_OFF = {
    "uncontrolled/angular_momentum_drift_rel": 1e-12,          # the claim is < 1e-9
    "uncontrolled/angular_momentum_drift_rel_spinning": 1e-12,
    "uncontrolled/angular_momentum_drift_abs_Nms": 1e-17,       # 1e-12 of the 9.4e-6 N m s scale
    "thermal/class_spread_K": 1e-9,
    # exact in the static limit for any number of modes: round-off of a ~1e-10 relative identity
    "modal/convergence/rows/disp_rel_error_corrected": 1e-8,
    "vibration/static_correction/max_node_disp_error_m/corrected": 1e-13,   # ~6e-16 m
    "uncontrolled/linear_momentum_drift_rel": 1e-12,
    "uncontrolled/external_torque/linear_momentum_drift_rel": 1e-12,
    # errors of 1e-6..1e-9 relative against the full FE (100 modes): differences of eigenvalues
    # from two solvers, round-off-limited at the small end
    "modal/convergence/rows/freq_rel_error_recoil": 1e-9,
}


@pytest.fixture(scope="module")
def committed() -> dict[str, Any]:
    assert DEFAULT_JSON.exists(), "docs/reproduction.json is missing: run `cosim reproduce`"
    return json.loads(DEFAULT_JSON.read_text())


def _rtol(path: str) -> float:
    keys = [k for k in RTOL if path == k or path.startswith(k + "/")]
    assert keys, f"no tolerance for {path}"
    return RTOL[max(keys, key=len)]


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def compare(new: Any, ref: Any, path: str, problems: list[str], scale: float | None = None) -> int:
    """Walk both trees; append a line to ``problems`` per disagreement. Returns leaves compared."""
    if isinstance(ref, dict) or isinstance(new, dict):
        if not (isinstance(ref, dict) and isinstance(new, dict)):
            problems.append(f"{path}: {type(new).__name__} vs committed {type(ref).__name__}")
            return 0
        for k in sorted(set(ref) - set(new)):
            problems.append(f"{path}/{k}: in the committed JSON, not regenerated")
        for k in sorted(set(new) - set(ref)):
            problems.append(f"{path}/{k}: regenerated, not in the committed JSON")
        return sum(compare(new[k], ref[k], f"{path}/{k}", problems)
                   for k in sorted(set(ref) & set(new)) if "wall" not in k and f"{path}/{k}" not in MEASURED)
    if isinstance(ref, list) or isinstance(new, list):
        if not (isinstance(ref, list) and isinstance(new, list)) or len(ref) != len(new):
            problems.append(f"{path}: {new!r:.80} vs committed {ref!r:.80}")
            return 0
        nums = [abs(x) for x in ref if _is_number(x) and math.isfinite(x)]
        s = max(nums) if nums and len(nums) == len(ref) else None
        return sum(compare(a, b, f"{path}[{i}]", problems, s) for i, (a, b) in enumerate(zip(new, ref)))
    if _is_number(ref) and _is_number(new):
        key = re.sub(r"\[\d+\]", "", path)
        if math.isnan(ref) or math.isnan(new):
            ok = math.isnan(ref) and math.isnan(new)
        elif math.isinf(ref) or math.isinf(new):
            ok = ref == new
        elif key in ROUND_OFF:
            ok = abs(new - ref) <= ROUND_OFF[key]
        else:
            tol = _rtol(key) * (scale if scale is not None else max(abs(new), abs(ref)))
            ok = abs(new - ref) <= tol
        if not ok:
            problems.append(f"{path}: {new!r} vs committed {ref!r} (rel {abs(new - ref) / max(abs(ref), 1e-300):.2e})")
        return 1
    if type(new) is not type(ref) or new != ref:
        problems.append(f"{path}: {new!r} vs committed {ref!r}")
    return 1


def _check_sections(sections, committed):
    new = json.loads(json.dumps(run_sections(sections, echo=False)))   # what --json would write
    problems: list[str] = []
    counts = {s: compare(new[s], committed[s], s, problems) for s in sections}
    assert not problems, f"{len(problems)} numbers differ from docs/reproduction.json " \
                         "(rerun `cosim reproduce` if the change is intended):\n" + "\n".join(problems[:40])
    return counts


def test_fast_sections_regenerate_the_committed_numbers(committed):
    counts = _check_sections(FAST_SECTIONS, committed)
    # the walk really reaches the numbers (a JSON of empty objects would compare nothing)
    assert all(n > 10 for n in counts.values()), counts


@pytest.mark.slow
def test_slow_sections_regenerate_the_committed_numbers(committed):
    counts = _check_sections(SLOW_SECTIONS, committed)
    assert all(n > 10 for n in counts.values()), counts


def test_every_section_is_covered(committed):
    assert set(FAST_SECTIONS) | set(SLOW_SECTIONS) == set(SECTIONS)
    assert set(committed) - {"_meta"} == set(SECTIONS)


# --------------------------------------------------------------------------- the comparison itself
def test_compare_reports_missing_keys_lengths_and_numbers():
    ref = {"a": [1.0, 2.0], "b": {"c": 1.0, "d": "x"}, "e": True}
    problems: list[str] = []
    compare({"a": [1.0, 2.0], "b": {"c": 1.0, "d": "x"}, "e": True}, ref, "modal", problems)
    assert problems == []
    cases = [
        {"a": [1.0, 2.0], "b": {"c": 1.0}, "e": True},                       # missing key
        {"a": [1.0, 2.0], "b": {"c": 1.0, "d": "x", "z": 0}, "e": True},     # extra key
        {"a": [1.0], "b": {"c": 1.0, "d": "x"}, "e": True},                  # shorter list
        {"a": [1.0, 2.0 + 1e-6], "b": {"c": 1.0, "d": "x"}, "e": True},      # number off by 5e-7
        {"a": [1.0, 2.0], "b": {"c": 1.0, "d": "y"}, "e": True},             # string
        {"a": [1.0, 2.0], "b": {"c": 1.0, "d": "x"}, "e": 1},                # bool vs int
    ]
    for new in cases:
        problems = []
        compare(new, ref, "modal", problems)
        assert len(problems) == 1, (new, problems)
    problems = []
    compare({"a": [1.0, 2.0 + 1e-12]}, {"a": [1.0, 2.0]}, "modal", problems)
    assert problems == []


# --------------------------------------------------------------------------- deterministic report
DATE = re.compile(r"\b\d{4}-\d{2}-\d{2}\b")
WALL = re.compile(r"wall", re.I)


def test_rendering_the_committed_json_is_deterministic(committed):
    a = render_markdown(committed)
    b = render_markdown(json.loads(DEFAULT_JSON.read_text()))
    assert a.encode() == b.encode()
    # _meta beyond the section order (older files carry wall times, a date, the Python version)
    # does not reach the report
    meta = dict(committed.get("_meta", {}))
    bare = {**committed, "_meta": {"sections": meta.get("sections", list(SECTIONS))}}
    noisy = {**committed, "_meta": {**meta, "wall_s": {"modal": 123.0}, "date": "1999-01-02",
                                    "python": "0.0.0"}}
    assert render_markdown(bare) == a == render_markdown(noisy)


def test_regenerated_result_carries_no_wall_time_or_date():
    r = run_sections(["modal"], echo=False)
    assert r["_meta"] == {"sections": ["modal"]}
    text = json.dumps(r)
    assert not DATE.search(text) and not WALL.search(text)


def test_driver_renders_no_dates_or_wall_times(committed):
    """The driver's own lines (header, section order, footer): every section but 'cosim'."""
    sections = [s for s in SECTIONS if s != "cosim"]
    md = render_markdown({**{s: committed[s] for s in sections}, "_meta": {"sections": sections}})
    assert not DATE.search(md), DATE.search(md)
    assert not WALL.search(md), md[max(0, WALL.search(md).start() - 80):][:160]


def test_rendered_report_has_no_dates_or_wall_times(committed):
    md = render_markdown(committed)
    assert not DATE.search(md)
    assert not WALL.search(md)
