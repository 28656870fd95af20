"""Value exchange: which outputs drive which inputs, when outputs become visible, and the moves.

The exchange of a run holds the links between slaves compiled into *transfers*
(read a source, write a target), the *publishing* of multi-rate slaves' outputs
and a *version* per slave (how often its outputs changed). Algorithms move
values only through it (:meth:`Exchange.transfer_function`,
:meth:`Exchange.publish_function`), the recorder reads the published values
through :meth:`Exchange.reader`.

Publishing. A slave stepping every base step publishes as it steps. A slave
with step multiple ``m > 1`` that stepped at ``t_n`` holds its values at
``t_n+m`` internally from then on; they are published (visible to the other
slaves and to the recorders) only when master time reaches ``t_n+m``, and
until then the values of ``t_n`` are held, so no slave or recorder ever sees a
value before its time.

Moves are skipped when nothing can have changed: a transfer whose source has
not stepped since the last move (same version) and declares no direct
feedthrough is not repeated. Links of one source to one target are merged into
one read and one write, several sources into one target are written in one
call, outputs that several targets read are read once per version, and a
slave pair that can move port to port does so (:meth:`cosim.slaves.Slave.direct_transfer`).
"""

from __future__ import annotations

from copy import copy
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from components.errors import CosimError

from cosim.slaves.base import Slave

__all__ = ["Exchange", "Link", "Coupling", "converted"]


@dataclass(frozen=True)
class Link:
    """Scalars ``source_scalars`` of slave ``source`` drive ``target_scalars`` of ``target``.

    ``convert`` (``"real"``, ``"integer"``, ``"boolean"``) converts numeric values on the
    way; ``text`` moves String values.
    """

    source: str
    source_scalars: tuple[str, ...]
    target: str
    target_scalars: tuple[str, ...]
    convert: str | None = None
    text: bool = False


def converted(write: Callable[[np.ndarray], None], convert: str | None) -> Callable[[np.ndarray], None]:
    """``write`` with a link's conversion (``"integer"``: rounded, ``"boolean"``: ``x != 0``, None: as is)."""
    if convert == "integer":
        return lambda a: write(np.rint(a))
    if convert == "boolean":
        return lambda a: write((np.asarray(a) != 0).astype(float))
    return write


def _merged(links: Sequence[Link], slaves: Mapping[str, Slave]) -> list[Link]:
    """The links with every group of one source, one target and one way of moving merged into one.

    One get and one set per source/destination pair and macro step instead of
    one per connection. Numeric links merge only where the target scalars are
    of one FMI type (one set call); a scalar that two links would write stays
    in separate links (never happens in a checked system: one source per input).
    """
    groups: dict[tuple, list[Link]] = {}
    for link in links:
        dst = slaves[link.target].variables
        typ = "String" if link.text else {dst[s].type for s in link.target_scalars if s in dst}
        key = (link.source, link.target, link.convert, link.text,
               typ if isinstance(typ, str) else (next(iter(typ)) if len(typ) == 1 else id(link)))
        groups.setdefault(key, []).append(link)
    out = []
    for group in groups.values():
        if len(group) == 1:
            out.append(group[0])
            continue
        targets = [s for g in group for s in g.target_scalars]
        if len(set(targets)) != len(targets):
            out.extend(group)
            continue
        first = group[0]
        out.append(Link(first.source, tuple(s for g in group for s in g.source_scalars), first.target,
                        tuple(targets), first.convert, first.text))
    return out


@dataclass
class _Published:
    """Published view of a multi-rate slave's outputs: ``live`` read when its step ends."""

    live: Callable[[], Any]
    value: Any = None
    #: the scalars read (numeric ones: several readers of one slave are read in one call, see
    #: :meth:`Execution._publish_plan`)
    scalars: tuple[str, ...] = ()
    text: bool = False

    def refresh(self) -> None:
        self.value = self.live()


@dataclass
class _SharedRead:
    """The outputs of one source that several transfers move, read once per source version."""

    live: Callable[[], np.ndarray]
    seen: int | None = None  # the source version last read (None: read again)
    value: np.ndarray | None = None

    def slice(self, version: dict[str, int], name: str, start: int, stop: int,
              total: int) -> Callable[[], np.ndarray]:
        """A reader of elements ``start:stop`` of the shared read (a view, used at once by its transfer)."""
        if start == 0 and stop == total:
            def read_whole() -> np.ndarray:
                v = version[name]
                if self.seen != v:
                    self.value = self.live()
                    self.seen = v
                return self.value  # type: ignore[return-value]  # read just above
            return read_whole

        def read() -> np.ndarray:
            v = version[name]
            if self.seen != v:
                self.value = self.live()
                self.seen = v
            return self.value[start:stop]  # type: ignore[index]  # read just above
        return read


@dataclass(slots=True)
class _Transfer:
    """One link, compiled: read the (published) source, write the target.

    ``seen`` is the source version last moved (``None``: always move, the source
    may have direct feedthrough); ``live`` reads the source's current outputs
    (used at initialisation, before anything is published). A direct transfer
    (:meth:`cosim.slaves.base.Slave.direct_transfer`) has no ``read`` nor ``live``:
    ``write()`` moves the values.
    """

    source: str
    read: Callable[[], np.ndarray] | None
    write: Callable[..., None]
    live: Callable[[], Any] | None
    seen: int | None = None


def _combined_move(sources: list[str], reads: list[Callable[[], np.ndarray]], sizes: list[int],
                   write: Callable[[np.ndarray], None], seen: list[int | None],
                   version: dict[str, int]) -> Callable[[], None]:
    """One write of the outputs of several sources (see :meth:`Execution._combine_writes`).

    ``seen[k]`` is the version of ``sources[k]`` last moved (None: always move);
    nothing is moved when no part changed.
    """
    buf = np.empty(sum(sizes))
    parts = []
    start = 0
    for k, (src, read, size) in enumerate(zip(sources, reads, sizes)):
        parts.append((k, src, read, slice(start, start + size)))
        start += size

    def move() -> None:
        for k, src, _, _ in parts:
            s = seen[k]
            if s is None or version[src] != s:
                break
        else:
            return
        for _, _, read, sl in parts:
            buf[sl] = read()
        write(buf)
        for k, src, _, _ in parts:
            if seen[k] is not None:
                seen[k] = version[src]
    return move


def _no_publish(n: int) -> None:
    """The publish of a system without multi-rate slaves that something reads."""


@dataclass(frozen=True)
class Coupling:
    """One numeric link as an iterating algorithm sees it: read the source, write the target.

    Attributes
    ----------
    link : Link
    size : int
        Number of scalars moved.
    read : callable
        ``read()``: the source's published outputs of this link (a new float array).
    write : callable
        ``write(values)``: set the target's inputs of this link (the link's conversion applied).
        The exchange's transfers do not know of such a write: an algorithm that writes
        through couplings and also uses transfers calls :meth:`Exchange.invalidate` first.
    """

    link: Link
    size: int
    read: Callable[[], np.ndarray]
    write: Callable[[np.ndarray], None]
    #: ``write_derivative(order, values)``: set the target inputs' ``order``-th time
    #: derivative for the next step (None: the target takes no input derivatives)
    write_derivative: Callable[[int, np.ndarray], None] | None = None


def _derivative_writer(target: Slave, link: Link) -> Callable[[int, np.ndarray], None] | None:
    """``write(order, values)`` of the input derivatives of a link's target, None when it takes none."""
    if not target.can_interpolate_inputs or link.convert is not None or link.text:
        return None
    writers: dict[int, Callable[[np.ndarray], None]] = {}

    def write(order: int, values: np.ndarray) -> None:
        w = writers.get(order)
        if w is None:
            w = writers[order] = target.derivative_writer(link.target_scalars, order)
        w(values)
    return write


class Exchange:
    """The compiled links, the publishing and the versions of one execution.

    Parameters
    ----------
    slaves : mapping of str to Slave
        The slaves by name.
    multiples : mapping of str to int
        Each slave's step multiple.
    links : sequence of Link
        What drives what (checked by the system before).
    n_steps : int
        The run's number of base steps (the last step publishes every slave).

    Attributes
    ----------
    version : dict of str to int
        How many times each slave's outputs changed (counted by the step plan
        for slaves stepping every base step, by :meth:`publish_function` for
        multi-rate ones). Read-only for algorithms.
    """

    def __init__(self, slaves: Mapping[str, Slave], multiples: Mapping[str, int], links: Sequence[Link],
                 n_steps: int) -> None:
        self.slaves = dict(slaves)
        self.multiple = dict(multiples)
        self.links = list(links)
        self.n_steps = int(n_steps)
        self._published: dict[str, list[_Published]] = {n: [] for n in self.slaves}
        self._transfers: dict[str, list[_Transfer]] = {n: [] for n in self.slaves}
        self._shared: list[_SharedRead] = []
        self._shared_by_source: dict[str, tuple[_SharedRead, dict[str, int]]] = {}
        links = _merged(self.links, self.slaves)
        self.version = {n: 0 for n in self.slaves}
        # a slave that can move values straight into the target (in-process components: port
        # to port, no array in between) does so where the master would read and write at once
        direct = {}
        for link in links:
            if not link.text and link.convert is None and self.multiple[link.source] == 1:
                move = self.slaves[link.source].direct_transfer(link.source_scalars, self.slaves[link.target],
                                                                link.target_scalars)
                if move is not None:
                    direct[id(link)] = move
        shared = self._shared_reads([link for link in links if id(link) not in direct])
        kept: list[Link] = []  # the links moved by a read and a write, in the order of their transfers
        for link in links:
            src = self.slaves[link.source]
            skip = src.no_feedthrough(link.source_scalars)
            if id(link) in direct:
                self._transfers[link.target].append(_Transfer(link.source, None, direct[id(link)], None,
                                                              -1 if skip else None))
                continue
            dst = self.slaves[link.target]
            write = (dst.text_writer(link.target_scalars) if link.text
                     else converted(dst.writer(link.target_scalars), link.convert))
            read = shared.get(id(link)) or self.reader(link.source, link.source_scalars, link.text, transfer=True)
            self._transfers[link.target].append(_Transfer(
                link.source, read, write,
                (src.text_reader if link.text else src.transfer_reader)(link.source_scalars), -1 if skip else None))
            kept.append(link)
        # initialisation moves link by link (only from sources already initialised); stepping
        # moves the values several sources send one target in one write (one FMI set call)
        self._init_transfers = {n: list(trs) for n, trs in self._transfers.items()}
        self._combined_seen: list[list[int | None]] = []
        self._combine_writes(kept)
        #: every numeric link as a read and a write of its own (for algorithms that iterate)
        self.couplings: tuple[Coupling, ...] = tuple(
            Coupling(link, len(link.source_scalars), self.reader(link.source, link.source_scalars),
                     converted(self.slaves[link.target].writer(link.target_scalars), link.convert),
                     _derivative_writer(self.slaves[link.target], link))
            for link in self.links if not link.text)
        # the multi-rate slaves something reads, listed by finish() once the recorder has
        # made its readers too
        self._publishing: list[tuple[str, int, Callable[[], None]]] = []

    def finish(self) -> None:
        """Fix the publishing plan once every reader is made (the recorder's too)."""
        self._publishing = [(n, self.multiple[n], self._publish_plan(n)) for n, pubs in self._published.items()
                            if pubs]

    def reader(self, name: str, scalars: Sequence[str], text: bool = False,
               transfer: bool = False) -> Callable[[], Any]:
        """Reader of a slave's *published* outputs (``transfer``: its result is used at once, not kept).

        A slave stepping every base step publishes as it steps. A slave with step
        multiple ``m > 1`` that stepped at ``t_n`` holds its values at
        ``t_n+m`` internally from then on; they are published (visible to the
        other slaves and to the recorders) only when master time reaches
        ``t_n+m``, and until then the values of ``t_n`` are held.
        """
        slave = self.slaves[name]
        if self.multiple[name] == 1:
            return (slave.text_reader if text else slave.transfer_reader if transfer else slave.reader)(scalars)
        live = (slave.text_reader if text else slave.reader)(scalars)  # a new array: held until published
        pub = _Published(live, scalars=tuple(scalars), text=text)  # filled when the slaves are initialised
        self._published[name].append(pub)
        return lambda: pub.value

    def check_reader(self, name: str, scalars: Sequence[str]) -> Callable[[], np.ndarray]:
        """Reader of numeric outputs ``scalars`` of slave ``name`` for a check of their current values.

        Outputs that a transfer already reads once per source version (a source
        stepping every base step, without direct feedthrough) come from that read:
        no second FMI get of values that cannot have changed. Otherwise as
        :meth:`reader` (the array returned is used at once, not kept).
        """
        entry = self._shared_by_source.get(name)
        if entry is None or not all(sc in entry[1] for sc in scalars):
            return self.reader(name, scalars)
        cache, pos = entry
        version, live = self.version, cache.live
        idx = np.array([pos[sc] for sc in scalars], dtype=np.intp)
        whole = len(idx) == len(pos) and bool(np.array_equal(idx, np.arange(len(pos))))

        def read() -> np.ndarray:
            v = version[name]
            if cache.seen != v:
                cache.value = live()
                cache.seen = v
            value: np.ndarray = cache.value  # type: ignore[assignment]  # read just above
            return value if whole else value[idx]
        return read

    def publish_function(self) -> Callable[[int], None]:
        """The function ``publish(n)``: publish the multi-rate slaves whose step ends at base step ``n``.

        Their held values are refreshed and their versions counted. The
        lookups are done once here; call it once per macro step with the base
        step reached.
        """
        pubs = list(self._publishing)
        if not pubs:
            return _no_publish
        last, version = self.n_steps, self.version

        def publish(n: int) -> None:
            for name, m, refresh in pubs:
                if n % m == 0 or n == last:
                    refresh()
                    version[name] += 1
        return publish

    def publish_all(self) -> None:
        """Publish every multi-rate slave's current outputs (after initialisation)."""
        for _, _, refresh in self._publishing:
            refresh()

    def initial_transfers(self, name: str) -> list[Callable[[set[str]], None]]:
        """The moves into slave ``name`` at initialisation, link by link, each given the slaves already initialised.

        Values move only from sources in that set; a source's current outputs
        are read (nothing is published yet).
        """
        def move(tr: _Transfer) -> Callable[[set[str]], None]:
            def run(done: set[str]) -> None:
                if tr.source in done:
                    tr.write() if tr.live is None else tr.write(tr.live())
            return run
        return [move(tr) for tr in self._init_transfers[name]]

    def published_values(self) -> dict[str, list[Any]]:
        """Copies of the values held for the multi-rate slaves (for a snapshot)."""
        return {n: [copy(pub.value) for pub in pubs] for n, pubs in self._published.items()}

    def restore_published(self, values: Mapping[str, Sequence[Any]]) -> None:
        """Put back values from :meth:`published_values` and forget what was moved (:meth:`invalidate`)."""
        for n, vals in values.items():
            for pub, v in zip(self._published[n], vals):
                pub.value = v.copy()
        self.invalidate()

    def invalidate(self) -> None:
        """Forget what was moved: every transfer moves again at its next call (after a state restore)."""
        for cache in self._shared:
            cache.seen = None
        for seen in self._combined_seen:
            for k, v in enumerate(seen):
                if v is not None:
                    seen[k] = -1
        for trs in self._transfers.values():
            for tr in trs:
                if tr.seen is not None:
                    tr.seen = -1

    def transfer_function(self, name: str) -> Callable[[], None] | None:
        """The function moving every connected input of slave ``name`` from its sources (None: it has none).

        A value is not moved again when its source has not stepped since the
        last move and declares no direct feedthrough (its outputs then cannot
        have changed): multi-rate sources cost nothing between their steps.
        The lookups are done once here.
        """
        trs = self._transfers[name]
        if not trs:
            return None
        version = self.version

        def transfer() -> None:
            for tr in trs:
                seen = tr.seen
                if seen is None:
                    read = tr.read
                    if read is None:
                        tr.write()
                    else:
                        tr.write(read())
                else:
                    v = version[tr.source]
                    if v != seen:
                        read = tr.read
                        if read is None:
                            tr.write()
                        else:
                            tr.write(read())
                        tr.seen = v
        return transfer

    def _publish_plan(self, name: str) -> Callable[[], None]:
        """The function publishing slave ``name``: its numeric readers in one read, then each takes its part.

        One call (one FMI get per type) instead of one per reader; every
        published value is a new array, as each reader's own read gives.
        """
        pubs = self._published[name]
        numeric = [p for p in pubs if not p.text]
        if len(numeric) < 2:
            def refresh_each() -> None:
                for pub in pubs:
                    pub.refresh()
            return refresh_each
        union = list(dict.fromkeys(sc for p in numeric for sc in p.scalars))
        pos = {sc: i for i, sc in enumerate(union)}
        read_all = self.slaves[name].transfer_reader(union)
        parts = [(p, np.array([pos[sc] for sc in p.scalars], dtype=np.intp)) for p in numeric]
        others = [p for p in pubs if p.text]

        def refresh() -> None:
            values = read_all()
            for pub, idx in parts:
                pub.value = values[idx]  # a gather: a new array
            for pub in others:
                pub.refresh()
        return refresh

    def _combine_writes(self, links: Sequence[Link]) -> None:
        """Replace, in the stepping transfers, the links of several sources into one target by one write.

        Only numeric links without conversion from sources stepping every base
        step, into target scalars of one FMI type (each written once): each
        source is read into its part of one buffer, then one writer sets all of
        them. The values moved are the same; a part whose source has not
        changed since the last move is set again with the value it already has
        when another part changed (never happens in a Gauss-Seidel or Jacobi
        step: every such source steps between two moves).
        """
        by_target: dict[str, list[tuple[Link, _Transfer]]] = {}
        for name, trs in self._transfers.items():
            ours = [tr for tr in trs if tr.read is not None]
            mine = [link for link in links if link.target == name]
            by_target[name] = list(zip(mine, ours))
        for name, pairs in by_target.items():
            group = [(link, tr) for link, tr in pairs
                     if not link.text and link.convert is None and self.multiple[link.source] == 1]
            if len(group) < 2:
                continue
            dst = self.slaves[name]
            scalars = [sc for link, _ in group for sc in link.target_scalars]
            types = {dst.variables[sc].type for sc in scalars if sc in dst.variables}
            if len(set(scalars)) != len(scalars) or len(types) != 1 or \
                    not types <= {"Real", "Integer", "Enumeration", "Boolean"}:
                continue
            try:
                write = dst.writer(scalars)
            except CosimError:
                continue
            seen = [tr.seen for _, tr in group]
            self._combined_seen.append(seen)
            move = _combined_move([link.source for link, _ in group], [tr.read for _, tr in group if tr.read],
                                  [len(link.target_scalars) for link, _ in group], write, seen, self.version)
            members = {id(tr) for _, tr in group}
            trs = self._transfers[name]
            at = next(k for k, tr in enumerate(trs) if id(tr) in members)
            rest = [tr for tr in trs if id(tr) not in members]
            rest.insert(min(at, len(rest)), _Transfer(group[0][0].source, None, move, None, None))
            self._transfers[name] = rest

    def _shared_reads(self, links: Sequence[Link]) -> dict[int, Callable[[], np.ndarray]]:
        """One read per source and version for the numeric links of a source (shared by its transfers).

        A source stepping every base step and without direct feedthrough changes
        its outputs only when it steps (its version): the outputs that several
        transfers need are read once per version, in one call, and each
        transfer takes its slice (by ``id(link)``).
        """
        by_source: dict[str, list[Link]] = {}
        for link in links:
            if not link.text and self.multiple[link.source] == 1:
                by_source.setdefault(link.source, []).append(link)
        out: dict[int, Callable[[], np.ndarray]] = {}
        for name, group in by_source.items():
            src = self.slaves[name]
            scalars = [sc for g in group for sc in g.source_scalars]
            if not src.no_feedthrough(scalars):
                continue
            # one link alone shares its read with the finite check of the recorder (check_reader)
            cache = _SharedRead(src.transfer_reader(scalars))
            self._shared.append(cache)
            self._shared_by_source[name] = (cache, {sc: i for i, sc in enumerate(scalars)})
            start = 0
            for link in group:
                stop = start + len(link.source_scalars)
                out[id(link)] = cache.slice(self.version, name, start, stop, len(scalars))
                start = stop
        return out

