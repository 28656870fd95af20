"""Times and steps of an SSD: start and stop from the ``DefaultExperiment``; the macro step and
the master's settings from our annotation, else libcosim's (OSP), else OMSimulator's; each
component's step multiple from our annotation, else its OSP step size hint."""

from __future__ import annotations

from typing import Any

from cosim.system.ssp.archive import SSPArchive
from cosim.system.ssp.elements import Element
from cosim.system.ssp.schema import ANNOTATION_TYPE, COSIM_NS, OMS_TYPE, OSP_NS, OSP_TYPE, SSD_NAME, annotation, \
    local_name, q

__all__ = ["system_settings", "settings", "osp_step", "oms_settings", "step_multiple"]


def system_settings(ssp: SSPArchive, root: Any, top_node: Any) -> dict[str, Any]:
    """The keyword arguments of :class:`~cosim.system.system.System` an SSD gives.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    root : lxml element
        ``ssd:SystemStructureDescription``.
    top_node : lxml element
        Its top ``ssd:System``.

    Returns
    -------
    dict
        ``start_time``, ``stop_time`` (the ``DefaultExperiment``), then what :func:`settings`
        reads from our annotation (on the top system, else on the root); the macro step from
        :func:`osp_step` or :func:`oms_settings` when our annotation has none (the latter also
        OMSimulator's relative tolerance, which its master gives the FMUs, as ``tolerance``).
    """
    a = annotation(top_node)
    if a is None:
        a = annotation(root)
    kw: dict[str, Any] = {}
    de = root.find(q("ssd", "DefaultExperiment"))
    if de is not None:
        for attr, k in (("startTime", "start_time"), ("stopTime", "stop_time")):
            if de.get(attr) is not None:
                kw[k] = float(de.get(attr))
    if a is not None:
        kw.update(settings(ssp, a))
    if "macro_step" not in kw:  # an SSP written for libcosim / OSP tools
        kw.update(osp_step(ssp, root))
    if "macro_step" not in kw:  # an SSP written by OMSimulator
        kw.update(oms_settings(ssp, top_node))
    return kw


def settings(ssp: SSPArchive, a: Any) -> dict[str, Any]:
    """The master's settings in our system annotation.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    a : lxml element
        The annotation's ``cosim:System`` element.

    Returns
    -------
    dict
        Any of ``macro_step``, ``record_every``, ``tolerance``, ``algorithm``, ``order``, ``record``.
    """
    kw: dict[str, Any] = {}
    where = f"{SSD_NAME} line {a.sourceline}: annotation {ANNOTATION_TYPE}"
    try:
        if a.get("macroStep") is not None:
            kw["macro_step"] = float(a.get("macroStep"))
        if a.get("recordEvery") is not None:
            kw["record_every"] = int(a.get("recordEvery"))
        if a.get("tolerance") is not None:
            kw["tolerance"] = float(a.get("tolerance"))
    except ValueError as exc:
        ssp.fail(f"{where}: {exc}")
    if a.get("algorithm"):
        kw["algorithm"] = a.get("algorithm")
    order = a.findall(f"{{{COSIM_NS}}}Order")
    if order:
        kw["order"] = [o.get("component") for o in order]
    rec = a.get("record")
    if rec in ("outputs", "connected"):
        kw["record"] = rec
    elif rec == "list":
        kw["record"] = [r.get("name") for r in a.findall(f"{{{COSIM_NS}}}Record")]
    return kw


def osp_step(ssp: SSPArchive, root: Any) -> dict[str, Any]:
    """The macro step of libcosim's annotation (``osp:FixedStepAlgorithm baseStepSize`` in the
    ``DefaultExperiment``), if any.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    root : lxml element
        ``ssd:SystemStructureDescription``.

    Returns
    -------
    dict
        ``{"macro_step": step}``, or empty.
    """
    fs = root.find(f"{q('ssd', 'DefaultExperiment')}/{q('ssd', 'Annotations')}/"
                   f"{q('ssc', 'Annotation')}[@type='{OSP_TYPE}']/{{{OSP_NS}}}Algorithm/"
                   f"{{{OSP_NS}}}FixedStepAlgorithm")
    if fs is None:
        return {}
    try:
        return {"macro_step": float(fs.get("baseStepSize"))}
    except (TypeError, ValueError):
        ssp.fail(f"{SSD_NAME} line {fs.sourceline}: osp:FixedStepAlgorithm baseStepSize "
                 f"{fs.get('baseStepSize')!r} is not a number")


def oms_settings(ssp: SSPArchive, top_node: Any) -> dict[str, Any]:
    """The macro step and tolerance of OMSimulator's ``org.openmodelica`` annotation
    (``FixedStepMaster stepSize`` and ``relativeTolerance``, on the top system or on the nested
    one that holds the FMUs), if any. OMSimulator's master gives that tolerance to every FMU
    (``fmi2SetupExperiment``), so it is the system's ``tolerance`` here.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    top_node : lxml element
        The top ``ssd:System``.

    Returns
    -------
    dict
        ``macro_step`` and ``tolerance`` where given, or empty.

    Raises
    ------
    SSPError
        A step size or tolerance that is no number, or nested systems with different ones.
    """
    steps: dict[float, int] = {}
    tols: dict[float, int] = {}
    for a in top_node.iter(q("ssc", "Annotation")):
        if a.get("type") != OMS_TYPE:
            continue
        for e in a.iter():
            if isinstance(e.tag, str) and local_name(e.tag) == "FixedStepMaster":
                for attr, found in (("stepSize", steps), ("relativeTolerance", tols)):
                    if e.get(attr) is None:
                        continue
                    try:
                        found.setdefault(float(e.get(attr)), e.sourceline)
                    except ValueError:
                        ssp.fail(f"{SSD_NAME} line {e.sourceline}: FixedStepMaster {attr} "
                                 f"{e.get(attr)!r} is not a number")
    for what, found in (("step sizes", steps), ("relative tolerances", tols)):
        if len(found) > 1:
            ssp.fail(f"{SSD_NAME} line {max(found.values())}: {OMS_TYPE} annotations give different {what} "
                     f"{sorted(found)} to nested systems; one is supported")
    out = {"macro_step": next(iter(steps))} if steps else {}
    return out | ({"tolerance": next(iter(tols))} if tols else {})


def step_multiple(ssp: SSPArchive, c: Element, macro_step: float) -> int:
    """A component's step multiple: our annotation's ``stepMultiple``, else its
    ``osp:StepSizeHint`` over the macro step, else 1.

    Parameters
    ----------
    ssp : SSPArchive
        The archive (for the messages).
    c : Element
        The component (loaded).
    macro_step : float
        The system's macro step, s.

    Returns
    -------
    int
        The multiple.

    Raises
    ------
    SSPError
        A multiple that is no integer, or a hint that is no whole multiple of the macro step.
    """
    a = c.annotation
    multiple = 1
    if a is not None and a.get("stepMultiple") is not None:
        try:
            multiple = int(a.get("stepMultiple"))
        except ValueError:
            ssp.fail(f"{SSD_NAME} line {a.sourceline}: stepMultiple {a.get('stepMultiple')!r} "
                     "is not an integer")
    hint = c.node.find(f"{q('ssd', 'Annotations')}/{q('ssc', 'Annotation')}[@type='{OSP_TYPE}']/"
                       f"{{{OSP_NS}}}StepSizeHint")
    if (a is None or a.get("stepMultiple") is None) and hint is not None:
        try:
            ratio = float(hint.get("value")) / macro_step
        except (TypeError, ValueError, ZeroDivisionError):
            ratio = float("nan")
        if not (ratio >= 1 and abs(ratio - round(ratio)) <= 1e-9 * ratio):
            ssp.fail(f"{SSD_NAME} line {hint.sourceline}: osp:StepSizeHint {hint.get('value')!r} of "
                     f"{c.label} is not a whole multiple of the macro step {macro_step!r} s")
        multiple = int(round(ratio))
    return multiple
