"""The ``<ModelStructure>`` of an FMU: which knowns each output depends on.

A component computes its outputs in ``initialize`` and ``step`` only, never when an
input is set (the component protocol, :mod:`components.base`). So:

* at communication points no output depends on an input directly: every
  ``<Outputs>/<Unknown>`` (FMI 2.0) and ``<Output>`` (FMI 3.0) carries
  ``dependencies=""``;
* in Initialization Mode an output is computed from the parameters and inputs set so
  far (the FMU initialises the component on demand, ``fmus/slave_common.py``): each
  ``<InitialUnknowns>/<Unknown>`` (FMI 2.0) and ``<InitialUnknown>`` (FMI 3.0) lists
  the inputs the component declares for that output
  (:attr:`components.base.Component.initial_dependencies`, every input when it
  declares nothing) and every parameter. Parameters are the variables with
  ``initial="exact"``, knowns of Initialization Mode (FMI 2.0 section 2.2.8, FMI 3.0
  section 2.4.8); listing all of them is exact to the model's data flow at the level
  the FMU offers (a parameter changes derived data every output may read) and builds
  no loop, since a parameter is never connected.

A vector port stands for all its elements: an element of an output depends on
every element of a declared input. FMI 2.0 names the knowns by their 1-based index
in ``<ModelVariables>``, FMI 3.0 by value reference; both lists are in ascending
order. There are no continuous states exposed, hence no ``<Derivatives>``.

Like ``slave_common.py``, this file is packed into every FMU as a private module
(:data:`fmus.adapter.SHARED`), so it imports the standard library only.
"""

__all__ = ["input_dependencies", "write_fmi2", "write_fmi3"]


def input_dependencies(component):
    """Output port -> the input ports its Initialization Mode value depends on.

    From the class attribute ``initial_dependencies`` of ``component`` (None: every
    output on every input; an output left out depends on no input).

    Raises
    ------
    ValueError
        One line naming the component and the name that is not an output, or not an input.
    """
    ports = component.ports
    outputs = [p.name for p in ports.values() if p.causality == "output"]
    inputs = [p.name for p in ports.values() if p.causality == "input"]
    declared = type(component).initial_dependencies
    if declared is None:
        return {o: list(inputs) for o in outputs}
    owner = type(component).__name__
    if not hasattr(declared, "items"):
        raise ValueError(f"{owner}.initial_dependencies: expected a mapping of output names to input names "
                         f"(or None), got {type(declared).__name__}")
    out = {o: [] for o in outputs}
    for o, deps in declared.items():
        if o not in out:
            raise ValueError(f"{owner}.initial_dependencies: {o!r} is not an output port; outputs are: "
                             f"{', '.join(outputs) or '(none)'}")
        if not isinstance(deps, (list, tuple, set, frozenset)):
            got = f"the text {deps!r}" if isinstance(deps, str) else type(deps).__name__
            raise ValueError(f"{owner}.initial_dependencies[{o!r}]: expected a sequence of input names, "
                             f"got {got}")
        for d in deps:
            if d not in inputs:
                raise ValueError(f"{owner}.initial_dependencies[{o!r}]: {d!r} is not an input port; inputs "
                                 f"are: {', '.join(inputs) or '(none)'}")
        out[o] = [i for i in inputs if i in set(deps)]  # declaration order of the ports
    return out


def _knowns(component, key_of):
    """Output port -> the sorted keys of its knowns in Initialization Mode.

    ``key_of(port name)`` gives the index or value reference of each of its variables.
    """
    params = sorted(k for p in component.ports.values() if p.causality == "parameter" for k in key_of(p.name))
    deps = {}
    for o, ins in input_dependencies(component).items():
        deps[o] = sorted(set(params).union(k for i in ins for k in key_of(i)))
    return deps


def _port_of(name):
    """The port of a variable name: ``x[3]`` -> ``x``; a plain name is its own port."""
    if name.endswith("]") and "[" in name:
        base, _, idx = name[:-1].rpartition("[")
        if idx.isdigit():
            return base
    return name


def _text(keys):
    return " ".join(str(k) for k in keys)


def write_fmi2(root, component, element_factory):
    """Fill ``<Outputs>`` and ``<InitialUnknowns>`` of an FMI 2.0 model description ``root``.

    ``element_factory`` is ``xml.etree.ElementTree.SubElement``. The ``<Outputs>`` pythonfmu
    wrote (one ``<Unknown index>`` per output, in index order) get ``dependencies=""``; any
    ``<InitialUnknowns>`` is replaced by one ``<Unknown>`` per output with its knowns.
    """
    variables = root.find("ModelVariables").findall("ScalarVariable")
    index = {}
    for k, sv in enumerate(variables, start=1):
        index.setdefault(_port_of(sv.get("name")), []).append(k)
    deps = _knowns(component, lambda port: index.get(port, []))
    structure = root.find("ModelStructure")
    old = structure.find("InitialUnknowns")
    if old is not None:
        structure.remove(old)
    outputs = structure.find("Outputs")
    if outputs is None:
        return
    iu = element_factory(structure, "InitialUnknowns")
    for u in outputs.findall("Unknown"):
        u.set("dependencies", "")
        port = _port_of(variables[int(u.get("index")) - 1].get("name"))
        element_factory(iu, "Unknown", index=u.get("index"), dependencies=_text(deps[port]))


def write_fmi3(root, component, element_factory):
    """Fill ``<Output>`` and ``<InitialUnknown>`` of an FMI 3.0 model description ``root``.

    Outputs get ``dependencies=""``; every ``<InitialUnknown>`` (one per output, written by
    pythonfmu3; added when missing) gets its knowns by value reference, in the order of
    the outputs.
    """
    structure = root.find("ModelStructure")
    vrs, port_of_vr = {}, {}
    for v in root.find("ModelVariables"):
        name, vr = v.get("name"), v.get("valueReference")
        if name is None or vr is None or v.get("causality") == "independent":
            continue
        vrs.setdefault(_port_of(name), []).append(int(vr))
        port_of_vr[vr] = _port_of(name)
    deps = _knowns(component, lambda port: vrs.get(port, []))
    outputs = structure.findall("Output")
    for u in structure.findall("InitialUnknown"):
        structure.remove(u)
    for u in outputs:
        u.set("dependencies", "")
    for u in outputs:
        element_factory(structure, "InitialUnknown", valueReference=u.get("valueReference"),
                        dependencies=_text(deps[port_of_vr[u.get("valueReference")]]))
