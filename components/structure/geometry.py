"""Hoop-truss geometry: nodes, beams, beam classes and local beam frames.

Conventions (shared by the thermal and the structural components; tested across
the two):

* Antenna frame: origin at the centre of the bottom ring, ``z`` along the ring
  axis (towards the top ring), ``x`` through node 1.
* Nodes (paper numbering, 1-based): top ring 1..N at height ``H``, bottom ring
  N+1..2N at ``z = 0``, node k+N directly below node k. Node k sits at angle
  ``2 pi (k-1) / N``. Arrays here are 0-based: paper node ``k`` is index ``k-1``.
* Beams, 4 per bay, ordered by class: top chords ``[0, N)``, bottom chords
  ``[N, 2N)``, verticals ``[2N, 3N)`` (vertical ``2N+k`` at node ``k``), diagonals
  ``[3N, 4N)`` (diagonal of bay ``k`` between nodes k and k+1).
* Diagonals alternate by default (the paper's left/right inclined beams):
  in even bays (0-based) the diagonal runs from top node k to bottom node k+1
  ("falling" along the chord direction), in odd bays from bottom node k to top
  node k+1 ("rising"). ``pattern="uniform"`` makes every diagonal falling.
* Beam local frame: ``ex`` from node i to node j; ``ez`` is the component of a
  reference direction normal to ``ex`` (the ring axis ``z`` for chords and
  diagonals, the outward radial direction at the beam's midpoint for beams
  parallel to the axis); ``ey = ez x ex``, so ``(ex, ey, ez)`` is right-handed.
  The thermal perturbation temperatures ``T1``, ``T2`` are the components of the
  cos(phi) temperature field along ``ey`` and ``ez``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError

__all__ = ["HoopTruss", "hoop_truss", "BEAM_CLASSES", "MAX_BAYS", "MAX_ELEMENTS_PER_BEAM", "MAX_BAYS2_ELEMENTS",
           "check_truss_size"]

#: Largest number of bays accepted (the paper: 16). Per bay an FMU of the structure has
#: 12 input and 12 output scalar variables, the thermal one 16 outputs.
MAX_BAYS = 256
#: Largest number of frame elements per beam (the paper: 1).
MAX_ELEMENTS_PER_BEAM = 32
#: Largest ``n_bays**2 * elements_per_beam``. The structure's static correction keeps
#: dense maps of ``n_dof x 3 n_beams`` float64 values (reduction.residual_flexibility_maps),
#: ``n_dof = 24 N e - 12 N`` and ``n_beams = 4 N``: about ``2.3 kB * N**2 e``; this bound keeps
#: them under 0.3 GB (the paper's truss: 256, 0.6 MB).
MAX_BAYS2_ELEMENTS = 2**17


def check_truss_size(n_bays: int, elements_per_beam: int = 1, owner: str = "hoop_truss") -> None:
    """Raise :class:`ParameterError` unless the truss size is within the documented bounds.

    ``3 <= n_bays <= MAX_BAYS``, ``1 <= elements_per_beam <= MAX_ELEMENTS_PER_BEAM`` and
    ``n_bays**2 * elements_per_beam <= MAX_BAYS2_ELEMENTS`` (memory of the FE model).
    """
    if not 3 <= n_bays <= MAX_BAYS:
        raise ParameterError(f"{owner}.n_bays = {n_bays}: expected an integer >= 3 and <= {MAX_BAYS}")
    if not 1 <= elements_per_beam <= MAX_ELEMENTS_PER_BEAM:
        raise ParameterError(f"{owner}.elements_per_beam = {elements_per_beam}: expected an integer >= 1 "
                             f"and <= {MAX_ELEMENTS_PER_BEAM}")
    if n_bays * n_bays * elements_per_beam > MAX_BAYS2_ELEMENTS:
        gb = 2304 * n_bays**2 * elements_per_beam / 1e9
        raise ParameterError(
            f"{owner}: n_bays = {n_bays} with elements_per_beam = {elements_per_beam} is too large a model "
            f"(n_bays^2 * elements_per_beam = {n_bays**2 * elements_per_beam} > {MAX_BAYS2_ELEMENTS}; its static "
            f"correction alone would take about {gb:.1f} GB)")

#: Beam class names, in the order of :attr:`HoopTruss.beam_class` codes.
BEAM_CLASSES = ("horizontal", "vertical", "diagonal_rising", "diagonal_falling")


@dataclass(frozen=True)
class HoopTruss:
    """A hoop truss as nodes and beams (see module docstring for conventions).

    Attributes
    ----------
    n_bays : int
    bay_width, height, radius : float
        Chord length, ring separation and ring radius (m).
    nodes : ndarray (2N, 3)
        Node coordinates in the antenna frame (m).
    beams : ndarray (4N, 2) of int
        0-based node indices ``(i, j)`` of each beam.
    beam_class : ndarray (4N,) of int
        Index into :data:`BEAM_CLASSES`.
    frames : ndarray (4N, 3, 3)
        Rows ``ex, ey, ez`` of each beam's local frame, in antenna coordinates.
    lengths : ndarray (4N,)
    clamped : tuple of int
        0-based indices of the clamped nodes.
    """

    n_bays: int
    bay_width: float
    height: float
    radius: float
    nodes: np.ndarray
    beams: np.ndarray
    beam_class: np.ndarray
    frames: np.ndarray
    lengths: np.ndarray
    clamped: tuple[int, ...] = field(default=())

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    @property
    def n_beams(self) -> int:
        return self.beams.shape[0]

    def class_names(self) -> list[str]:
        """Class name of every beam."""
        return [BEAM_CLASSES[c] for c in self.beam_class]


def beam_frame(p_i: np.ndarray, p_j: np.ndarray) -> np.ndarray:
    """Local frame (rows ex, ey, ez) of a beam from ``p_i`` to ``p_j``."""
    ex = p_j - p_i
    ex = ex / np.linalg.norm(ex)
    ref = np.array([0.0, 0.0, 1.0])
    if abs(ex @ ref) > 0.99:  # parallel to the ring axis: use the outward radial direction
        mid = 0.5 * (p_i + p_j)
        ref = np.array([mid[0], mid[1], 0.0])
        nr = np.linalg.norm(ref)
        ref = ref / nr if nr > 0 else np.array([1.0, 0.0, 0.0])
    ez = ref - (ref @ ex) * ex
    ez /= np.linalg.norm(ez)
    ey = np.cross(ez, ex)
    return np.vstack([ex, ey, ez])


def hoop_truss(n_bays: int = 16, bay_width: float = 2.0, height: float = 2.0,
               pattern: str = "alternating", clamped: tuple[int, ...] | None = None) -> HoopTruss:
    """Build the hoop truss of the paper (Section 3.1) or a variant.

    Parameters
    ----------
    n_bays : int
        Number of bays N (>= 3). The paper: 16.
    bay_width : float
        Chord length L between neighbouring ring nodes (m). The paper: 2.
    height : float
        Ring separation (m). The paper: 2.
    pattern : {'alternating', 'uniform'}
        Diagonal pattern; the paper's left/right inclined beams alternate.
    clamped : tuple of int, optional
        1-based (paper) numbers of clamped nodes; default ``(1, N + 1)``
        (the paper's nodes 1 and 17).

    Returns
    -------
    HoopTruss
    """
    if not isinstance(n_bays, (int, np.integer)) or isinstance(n_bays, (bool, np.bool_)) or n_bays < 3:
        raise ParameterError(f"hoop_truss.n_bays = {n_bays!r}: expected an integer >= 3")
    check_truss_size(int(n_bays))
    if not (np.isfinite(bay_width) and bay_width > 0):
        raise ParameterError(f"hoop_truss.bay_width = {bay_width!r}: expected a number > 0 (m)")
    if not (np.isfinite(height) and height > 0):
        raise ParameterError(f"hoop_truss.height = {height!r}: expected a number > 0 (m)")
    if pattern not in ("alternating", "uniform"):
        raise ParameterError(f"hoop_truss.pattern = {pattern!r}: expected 'alternating' or 'uniform'")
    n = int(n_bays)
    if clamped is None:
        clamped = (1, n + 1)
    bad = [c for c in clamped if not (isinstance(c, (int, np.integer)) and 1 <= c <= 2 * n)]
    if bad:
        raise ParameterError(
            f"hoop_truss.clamped: node(s) {bad} do not exist; nodes are numbered 1..{2 * n}"
        )
    radius = bay_width / (2.0 * np.sin(np.pi / n))
    ang = 2.0 * np.pi * np.arange(n) / n
    ring = np.column_stack([radius * np.cos(ang), radius * np.sin(ang)])
    nodes = np.vstack([np.column_stack([ring, np.full(n, height)]),
                       np.column_stack([ring, np.zeros(n)])])
    k = np.arange(n)
    k1 = (k + 1) % n
    top = np.column_stack([k, k1])
    bottom = np.column_stack([k + n, k1 + n])
    vertical = np.column_stack([k, k + n])
    if pattern == "alternating":
        falling = (k % 2) == 0
    else:
        falling = np.ones(n, dtype=bool)
    diag = np.where(falling[:, None], np.column_stack([k, k1 + n]), np.column_stack([k + n, k1]))
    beams = np.vstack([top, bottom, vertical, diag]).astype(int)
    cls = np.concatenate([np.zeros(2 * n, int), np.ones(n, int), np.where(falling, 3, 2)])
    frames = np.array([beam_frame(nodes[i], nodes[j]) for i, j in beams])
    lengths = np.linalg.norm(nodes[beams[:, 1]] - nodes[beams[:, 0]], axis=1)
    return HoopTruss(n, float(bay_width), float(height), float(radius), nodes, beams, cls,
                     frames, lengths, tuple(int(c) - 1 for c in clamped))
