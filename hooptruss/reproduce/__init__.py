"""`cosim reproduce`: the paper's analyses, each printed beside the paper's value.

Each section lives in its own module, which exposes::

    run(section: str) -> dict          # the section's JSON object
    report(section: str, result: dict) -> list[str]   # markdown lines, ours beside the paper's

:data:`SECTIONS` maps section names (the JSON keys) to those modules.
"""

from __future__ import annotations

SECTIONS: dict[str, str] = {
    "modal": "hooptruss.reproduce.modal",
    "thermal": "hooptruss.reproduce.thermal",
    "vibration": "hooptruss.reproduce.vibration",
    "uncontrolled": "hooptruss.reproduce.attitude",
    "controlled": "hooptruss.reproduce.attitude",
    "cosim": "hooptruss.reproduce.cosim_study",
    "reduction": "hooptruss.reproduce.reduction",
    "orbit": "hooptruss.reproduce.orbit",
    "coupling": "hooptruss.reproduce.coupling",
}
