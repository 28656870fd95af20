"""What a run returns: the recorded table and how the run ended."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cosim.errors import TerminationRequested

__all__ = ["RunResult"]


@dataclass
class RunResult:
    """What a run returns: the recorded table and how it ended."""

    columns: list[str]
    time: np.ndarray
    values: np.ndarray
    wall_s: float
    steps: int
    error: BaseException | None = None
    calls: dict[str, int] = field(default_factory=dict)
    #: set when a slave requested termination: the run ended normally at its time
    terminated: TerminationRequested | None = None
    #: String columns (``component.variable``) and their values, one tuple per recorded row
    text_columns: list[str] = field(default_factory=list)
    text: list[tuple[str, ...]] = field(default_factory=list)
    #: what the algorithm reported of the run (:attr:`cosim.core.plan.StepPlan.stats`)
    stats: dict = field(default_factory=dict)

    def text_column(self, name: str) -> list[str]:
        """Values of one recorded String column."""
        try:
            i = self.text_columns.index(name)
        except ValueError:
            raise KeyError(f"no recorded String column {name!r}; they are: {', '.join(self.text_columns) or '(none)'}") from None
        return [row[i] for row in self.text]

    def column(self, name: str) -> np.ndarray:
        """Values of one recorded column (``component.variable``)."""
        try:
            return self.values[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no recorded column {name!r}; columns are: {', '.join(self.columns[:20])}"
                           + (" ..." if len(self.columns) > 20 else "")) from None
