"""Mode shapes of the hoop truss as an animated Rerun recording.

:func:`log_modes` computes the modes of the clamped truss
(:func:`components.structure.fem.modal_analysis`) and writes one entity per
mode, ``/modes/mode<k>``, each drawn in its own 3D view named with its
frequency and label: the undeformed truss (grey, static) and the deformed one
(beams in the class colours of :data:`hooptruss.truss_view.CLASS_COLORS`),
animated over one period on a ``phase`` sequence timeline
(``u(phase) = amplitude * sin(2 pi phase / frames) * phi_k / max|phi_k|``),
so all modes swing in step when the timeline plays.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from components.structure.fem import build_model, mode_labels, modal_analysis
from components.structure.geometry import BEAM_CLASSES, hoop_truss

from .truss_view import CLASS_COLORS

__all__ = ["log_modes"]


def log_modes(path_rrd: str | Path, n_modes: int = 6, *, n_bays: int = 16, bay_width: float = 2.0,
              height: float = 2.0, elements_per_beam: int = 1, amplitude: float = 1.0, frames: int = 32,
              application_id: str = "hooptruss-modes") -> dict[str, Any]:
    """Write an ``.rrd`` recording that animates the first ``n_modes`` mode shapes.

    Parameters
    ----------
    path_rrd : path
        The recording to write.
    n_modes : int
        How many modes (lowest first).
    n_bays, bay_width, height, elements_per_beam
        The truss (as ``cosim modal``).
    amplitude : float
        Largest nodal translation drawn (m) at the peak of the swing.
    frames : int
        Frames per period on the ``phase`` timeline.
    application_id : str

    Returns
    -------
    dict
        ``frequencies_hz`` and ``labels`` of the logged modes and the ``path``.
    """
    import rerun as rr
    import rerun.blueprint as rrb

    if n_modes < 1 or frames < 2:
        raise ValueError("log_modes: n_modes >= 1 and frames >= 2")
    truss = hoop_truss(int(n_bays), float(bay_width), float(height))
    model = build_model(truss, elements_per_beam=int(elements_per_beam))
    res = modal_analysis(model, n_modes=int(n_modes))
    labels, _ = mode_labels(model, res.Phi)
    freqs = np.asarray(res.frequencies_hz)
    n = truss.n_nodes
    base = truss.nodes - truss.nodes.mean(axis=0)
    strips0 = base[truss.beams]
    colors = CLASS_COLORS[truss.beam_class]

    rec = rr.RecordingStream(application_id)
    path = Path(path_rrd)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec.save(str(path))
    try:
        rec.send_recording_name(f"hoop truss modes ({n_bays} bays)")
        rec.log("modes", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        lines = ["# mode shapes", "", f"{n_bays} bays, clamped at nodes 1 and {n // 2 + 1}; "
                 f"largest translation drawn {amplitude:g} m.", "", "| mode | frequency (Hz) | label |",
                 "|---|---|---|"]
        views = []
        for k in range(len(freqs)):
            phi = res.Phi[:, k].reshape(-1, 6)[:n, :3]  # translations of the truss nodes
            shape = phi / max(float(np.abs(phi).max()), 1e-300)
            ent = f"modes/mode{k + 1}"
            rec.log(f"{ent}/undeformed", rr.LineStrips3D(strips0, colors=[[90, 90, 90]], radii=0.01), static=True)
            rec.log(ent, rr.AnyValues(frequency_hz=float(freqs[k]), label=str(labels[k])), static=True)
            for f in range(frames):
                rec.set_time("phase", sequence=f)
                pos = base + amplitude * np.sin(2.0 * np.pi * f / frames) * shape
                rec.log(f"{ent}/beams", rr.LineStrips3D(pos[truss.beams], colors=colors, radii=0.03))
            name = f"mode {k + 1}: {freqs[k]:.4f} Hz ({labels[k]})"
            lines.append(f"| {k + 1} | {freqs[k]:.4f} | {labels[k]} |")
            views.append(rrb.Spatial3DView(origin=f"/{ent}", name=name))
        lines += ["", "Beam colours: " + ", ".join(f"{c}" for c in BEAM_CLASSES) + " (orange, blue, green, magenta)."]
        rec.log("modes_table", rr.TextDocument("\n".join(lines), media_type="text/markdown"), static=True)
        rec.send_blueprint(rrb.Blueprint(
            rrb.Horizontal(rrb.Grid(*views), rrb.TextDocumentView(origin="/modes_table", name="modes"),
                           column_shares=[4, 1]),
            rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
            rrb.TimePanel(state="collapsed", timeline="phase", play_state="playing", loop_mode="all")))
        rec.flush()
    finally:
        rec.disconnect()
    return {"path": str(path), "frequencies_hz": [float(x) for x in freqs], "labels": list(labels)}
