"""What applications plug into the generic master: models, algorithms, commands, recording extras.

The master knows no application. An application (ours is :mod:`hooptruss`, a
user's is theirs) registers, once per process:

* **models**: names that a system file's ``model = "..."`` resolves to, each an
  import path ``"package.module:Class"`` of a :class:`components.base.Component`
  subclass (imported only when used);
* **commands**: extra ``cosim`` sub-commands (``cosim modal``, ``cosim reproduce``);
* **recording extras**: a function ``system -> [extra, ...]`` that adds Rerun
  content (a 3D view) to recordings of the systems it recognises.

Algorithms are registered the same way (``jacobi`` and ``gauss-seidel`` are
built in) so that the TOML ``algorithm = "..."`` and ``--algorithm`` find them.

Registration goes through a *plugin*: a function ``register(registry)`` named
by an entry point in the ``cosim.plugins`` group of an installed distribution,
e.g. in ``pyproject.toml``::

    [project.entry-points."cosim.plugins"]
    myapp = "myapp.plugin:register"

Plugins are loaded lazily, on the first look-up. A script can also register
directly: ``from cosim.registry import registry; registry.add_model("Pump",
"mypkg.pump:Pump")``.
"""

from __future__ import annotations

import importlib
import threading
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any, Callable, Iterable

from components.errors import ComponentError

from cosim.algorithms import ALGORITHMS

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from cosim.observers.rerun import RecordingExtra

__all__ = ["ModelEntry", "CommandEntry", "Registry", "registry", "PLUGIN_GROUP"]

#: Entry-point group whose functions ``register(registry)`` are called on first use.
PLUGIN_GROUP = "cosim.plugins"


@dataclass(frozen=True)
class ModelEntry:
    """A model name and where its component class lives.

    Attributes
    ----------
    name : str
        What system files write as ``model = "..."``.
    target : str
        ``"package.module:Class"``.
    origin : str
        Who registered it (plugin name or ``"script"``), for messages.
    aliases : tuple of str
        Other names that resolve to the same entry.
    inprocess_only : bool
        Always runs in process (a master-side source such as ``Table``), never built as an FMU.
    """

    name: str
    target: str
    origin: str = "script"
    aliases: tuple[str, ...] = ()
    inprocess_only: bool = False

    def load(self) -> type:
        """Import and return the component class."""
        module, _, cls = self.target.partition(":")
        try:
            return getattr(importlib.import_module(module), cls)
        except (ImportError, AttributeError) as exc:
            raise ComponentError(f"model {self.name!r}: cannot import {self.target} "
                                 f"(registered by {self.origin}): {exc}") from None


@dataclass(frozen=True)
class CommandEntry:
    """An extra ``cosim`` sub-command.

    Attributes
    ----------
    name, help : str
    add_arguments : callable
        ``add_arguments(argparse.ArgumentParser)``.
    run : callable
        ``run(argparse.Namespace) -> int`` (the exit status).
    """

    name: str
    help: str
    add_arguments: Callable[[Any], None]
    run: Callable[[Any], int]


@dataclass
class Registry:
    """Models, algorithms, commands and recording extras known to the master."""

    models: dict[str, ModelEntry] = field(default_factory=dict)
    aliases: dict[str, str] = field(default_factory=dict)
    algorithms: dict[str, Callable[..., Any]] = field(default_factory=lambda: dict(ALGORITHMS))
    commands: dict[str, CommandEntry] = field(default_factory=dict)
    recording_extras: list[Callable[[Any], list]] = field(default_factory=list)
    _loaded: bool = False
    _lock: threading.RLock = field(default_factory=threading.RLock)
    _origin: str = "script"

    # ------------------------------------------------------------ registering
    def add_model(self, name: str, target: str, aliases: Iterable[str] = (), inprocess_only: bool = False) -> None:
        """Register a component class under ``name`` (and ``aliases``); ``inprocess_only``: never as an FMU."""
        if ":" not in target:
            raise ComponentError(f"model {name!r}: target {target!r} must be 'package.module:Class'")
        entry = ModelEntry(name, target, self._origin, tuple(aliases), inprocess_only)
        self.models[name] = entry
        for a in entry.aliases:
            self.aliases[a] = name

    def add_algorithm(self, name: str, factory: Callable[..., Any]) -> None:
        """Register an algorithm factory ``factory(order=None, **options) -> Algorithm`` under ``name``.

        The options are the keys of a system file's ``[algorithm]`` table (and
        ``--set algorithm.KEY=VALUE``), given as keyword arguments.
        """
        self.algorithms[name] = factory

    def add_command(self, name: str, help: str, add_arguments: Callable[[Any], None],
                    run: Callable[[Any], int]) -> None:
        """Register a ``cosim NAME`` sub-command."""
        self.commands[name] = CommandEntry(name, help, add_arguments, run)

    def add_recording_extras(self, fn: Callable[[Any], list["RecordingExtra"]]) -> None:
        """Register ``fn(system) -> list`` of Rerun extras for the systems it recognises
        (:class:`cosim.observers.rerun.RecordingExtra`; ``system`` is a :class:`cosim.system.System`)."""
        self.recording_extras.append(fn)

    # ------------------------------------------------------------ plugins
    def load_plugins(self) -> None:
        """Call every ``cosim.plugins`` entry point once (idempotent, thread-safe)."""
        with self._lock:
            if self._loaded:
                return
            self._loaded = True
            for ep in sorted(entry_points(group=PLUGIN_GROUP), key=lambda e: e.name):
                self._origin = f"plugin {ep.name!r}"
                try:
                    ep.load()(self)
                except Exception as exc:  # a broken plugin must not take the master down
                    raise ComponentError(f"cosim plugin {ep.name!r} ({ep.value}) failed to register: {exc}") from None
                finally:
                    self._origin = "script"
            # the master's own table source, after the plugins' models (unless one took the name)
            self.models.setdefault("Table", ModelEntry("Table", "cosim.slaves.table_source:TableSource", "cosim",
                                                       inprocess_only=True))

    # ------------------------------------------------------------ look-ups
    def model_names(self, fmu: bool = False) -> list[str]:
        """Every registered model name (plugins loaded first); ``fmu``: only those built as FMUs."""
        self.load_plugins()
        return [n for n, e in self.models.items() if not (fmu and e.inprocess_only)]

    def model(self, name: str) -> ModelEntry:
        """The entry of model ``name`` or an alias of it; a one-line error listing the models."""
        self.load_plugins()
        key = self.aliases.get(name, name)
        try:
            return self.models[key]
        except (KeyError, TypeError):
            raise ComponentError(f"no component model {name!r}; models are: "
                                 f"{', '.join(self.models) or '(none registered)'}") from None

    def has_model(self, name: Any) -> bool:
        """Whether ``name`` is a registered model or alias."""
        self.load_plugins()
        return isinstance(name, str) and (name in self.models or name in self.aliases)

    def component_class(self, name: str) -> type:
        """Import and return the class of model ``name``."""
        return self.model(name).load()

    def algorithm(self, name: str, order: Any = None, **options: Any) -> Any:
        """A new algorithm object for ``name`` with keyword ``options``.

        Raises
        ------
        ComponentError
            An unknown algorithm, an option it does not take (the ones it takes
            are listed) or a value it refuses, in one line.
        """
        self.load_plugins()
        try:
            factory = self.algorithms[name]
        except (KeyError, TypeError):
            raise ComponentError(f"algorithm {name!r} is unknown; algorithms are: "
                                 f"{', '.join(self.algorithms)}") from None
        takes = algorithm_options(factory)
        unknown = sorted(k for k in options if k not in takes)
        if unknown:
            raise ComponentError(f"algorithm {name!r} has no option {', '.join(map(repr, unknown))}; its options "
                                 f"are: {', '.join(sorted(takes)) or '(none)'}")
        try:
            return factory(order=order, **options)
        except (TypeError, ValueError) as exc:
            raise ComponentError(f"algorithm {name!r}: {' '.join(str(exc).split())}") from None

    def extras_for(self, system: Any, **options: Any) -> list:
        """Every registered recording extra that fits ``system``.

        ``options`` (e.g. ``deformation_scale``) go to the providers that take
        them by name; others are called with the system alone.
        """
        import inspect

        self.load_plugins()
        out: list = []
        for fn in self.recording_extras:
            params = inspect.signature(fn).parameters
            given = {k: v for k, v in options.items() if v is not None and k in params}
            out.extend(fn(system, **given))
        return out


#: The process-wide registry.
registry = Registry()


def algorithm_options(factory: Callable[..., Any]) -> list[str]:
    """The keyword options an algorithm factory takes besides ``order`` (from its signature)."""
    import inspect

    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return []
    return [n for n, p in params.items() if n not in ("self", "order")
            and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
