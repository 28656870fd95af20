"""The paper's values that the reproduction overlays are the paper's, and every paper figure is embedded.

tests/data/liu2022_excerpts.txt holds the lines of the paper's extracted text that carry the
numbers (verbatim, numbers run together as the extraction left them); the tests parse them
and compare with the constants the report and the figures use.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hooptruss import figures_paper
from hooptruss.figure_registry import FIGURES, JSON_FIGURES, PAPER_FIGURES, SERIES_FIGURES
from hooptruss.reproduce import attitude, modal, vibration
from hooptruss.reproduce.driver import DEFAULT_REPORT

EXCERPTS = Path(__file__).parent / "data" / "liu2022_excerpts.txt"
SCI = re.compile(r"(−?\d\.\d+) × 10−(\d+)")


def _blocks() -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    key = None
    for line in EXCERPTS.read_text(encoding="utf-8").splitlines():
        if line.startswith("# "):
            key = line[2:].strip()
            out.setdefault(key, [])
        elif key is not None:
            out[key].append(line)
    return out


def _num(s: str) -> float:
    m = SCI.fullmatch(s)
    if m:
        return float(m.group(1).replace("−", "-")) * 10.0 ** -int(m.group(2))
    return float(s.replace("−", "-"))


def _sci_row(line: str) -> tuple[str, list[float]]:
    """A Table 5/6 line: the time run into three ``d.ddd × 10−n`` values."""
    ms = list(re.finditer(r"\d\.\d{3} × 10−\d", line))
    return line[:ms[0].start()], [_num(m.group(0)) for m in ms]


BLOCKS = _blocks()


def test_table2_rows():
    eq15, fea, _ = BLOCKS["table2"]
    assert eq15.startswith("Results by Equation (15)") and fea.startswith("Multiphysics FEA")
    assert tuple(map(float, re.findall(r"\d\.\d{4}", eq15.removeprefix("Results by Equation (15)")))) \
        == modal.PAPER_HZ
    assert tuple(map(float, re.findall(r"\d\.\d{4}", fea.removeprefix("Multiphysics FEA")))) == modal.PAPER_FEA_HZ


def test_tables5_and_6_as_printed_and_reordered():
    for key, times, printed, rpy in (
            ("table5", attitude.TABLE5_TIMES, attitude.PAPER["angle_bias_deg_as_printed"],
             attitude.PAPER["angle_bias_deg"]),
            ("table6", attitude.TABLE6_TIMES, attitude.PAPER["rate_bias_deg_s_as_printed"],
             attitude.PAPER["rate_bias_deg_s"])):
        header, *rows = BLOCKS[key]
        axis_of = {"Rolling": "roll", "Yawing": "yaw", "Pitching": "pitch"}
        columns = [axis_of[c] for c in re.findall(r"(Rolling|Yawing|Pitching)", header)]
        assert columns == ["roll", "yaw", "pitch"] == attitude.PAPER["table_columns"]
        parsed = dict(_sci_row(line) for line in rows)
        assert tuple(parsed) == times
        for t, values in parsed.items():
            assert printed[t] == pytest.approx(values, rel=1e-12, abs=0)
            assert rpy[t] == [printed[t][columns.index(axis)] for axis in ("roll", "pitch", "yaw")]


def test_the_texts_numbers():
    one_s = [_num(m.group(0)) for m in SCI.finditer(BLOCKS["text_angle_bias_1s"][0])]
    assert one_s == pytest.approx(attitude.PAPER["angle_bias_deg_as_printed"]["1"], rel=1e-12)
    rate = [_num(m.group(0)) for m in SCI.finditer(BLOCKS["text_rate_bias_0.5s"][0])]
    assert rate == pytest.approx(attitude.PAPER["rate_bias_deg_s_as_printed"]["0.5"], rel=1e-12)
    torque = float(re.search(r"within (\d\.\d+) Nm", BLOCKS["text_torque"][0]).group(1))
    assert torque == attitude.PAPER["torque_max_Nm"]
    for key, node in (("figure10_node5", "5"), ("figure11_node9", "9")):
        v = [_num(x) for x in re.findall(r"−?\d+\.\d+", BLOCKS[key][0])]
        assert v[:3] == vibration.PAPER[node]["displacement_m"] and v[3:] == vibration.PAPER[node]["rotation_deg"]


def test_table3_rows():
    rows = BLOCKS["table3"]
    assert rows[:3] == ["1000000", "000000", "000000"]  # node 1: clamped
    number = r"−?\d\.\d{4}(?: × 10−\d)?"
    node2 = [rows[3].removeprefix("2"), rows[4], rows[5]]
    for line, ours in zip(node2, modal.PAPER_TABLE3["2"]):
        assert [_num(x) for x in re.findall(number, line)] == pytest.approx(ours, rel=1e-12)
    r1, r2, r3 = rows[6].removeprefix("32"), rows[7], rows[8]
    assert [_num(x) for x in re.findall(number, r1)] == pytest.approx(modal.PAPER_TABLE3["32"][0], rel=1e-12)
    assert [_num(x) for x in re.findall(number, r2)][:6] == pytest.approx(modal.PAPER_TABLE3["32"][1], rel=1e-12)
    assert r2.endswith("0.01150")          # the stray trailing "0" the constant's comment names
    # the garbled row: our reading, printed back as the paper prints each number, is the line
    assert "".join(f"{v:g}".replace("-", "−") for v in modal.PAPER_TABLE3["32"][2]) \
        == r3


def test_the_figures_overlay_these_constants():
    assert figures_paper.ATTITUDE_PAPER is attitude.PAPER
    assert figures_paper.VIBRATION_PAPER is vibration.PAPER


def test_figure_files_are_numbered_as_the_paper():
    for name, (_, cap) in FIGURES.items():
        m = re.match(r"fig(\d\d)_", name)
        if m:
            assert cap.startswith(f"Figure {int(m.group(1))}:"), name
        else:
            assert not cap.startswith("Figure"), name
    assert set(SERIES_FIGURES) | set(JSON_FIGURES) == set(FIGURES)
    assert 13 not in PAPER_FIGURES  # the paper's Figure 13 is the control block diagram


def test_report_embeds_each_paper_figure_once():
    md = DEFAULT_REPORT.read_text(encoding="utf-8")
    embeds = re.findall(r"!\[([^\]]*)\]\(([^)]+)\)", md)
    numbered: dict[int, list[str]] = {}
    for cap, path in embeds:
        assert (DEFAULT_REPORT.parent / path).is_file(), path
        m = re.match(r"Figure (\d+):", cap)
        if m:
            numbered.setdefault(int(m.group(1)), []).append(path)
    assert sorted(numbered) == list(PAPER_FIGURES)
    assert all(len(v) == 1 for v in numbered.values()), numbered
    for n, (path,) in numbered.items():
        assert Path(path).name.startswith(f"fig{n:02d}_")
