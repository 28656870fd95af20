"""examples/notebooks/quickstart.ipynb runs from top to bottom, and is committed without outputs."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOK = Path(__file__).resolve().parent.parent / "examples" / "notebooks" / "quickstart.ipynb"


def test_the_notebook_is_committed_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, "the notebook has no code"
    assert all(c.outputs == [] and c.execution_count is None for c in code), "commit it without outputs (Jupyter: Edit > Clear Outputs of All Cells)"


def test_the_notebook_runs_and_shows_its_table_plots_and_study(tmp_path, monkeypatch):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    # a kernel of this interpreter (not whatever "python3" kernel a machine has registered)
    spec = tmp_path / "jupyter" / "kernels" / "cosim-test"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "cosim tests", "language": "python"}))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    # run where it lives, as a user opening it would; it writes no file
    nbclient.NotebookClient(nb, timeout=300, kernel_name="cosim-test",
                            resources={"metadata": {"path": str(NOTEBOOK.parent)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    html = [o.data["text/html"] for o in outputs if o.output_type == "execute_result" and "text/html" in o.data]
    assert len(html) == 2 and "mass1.x" in html[0] and "x2_max" in html[1]  # the result table, the study
    assert html[1].count(">ok<") == 4                                         # four runs, all ok
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 2         # two figures
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "10000 macro steps" in text and "largest error of mass1.x" in text and "1000 steps" in text
