"""A case of the registry: one built-in scene with its builder, default end
time, outputs, probes and validation rows.

A builder declares its parameters once: names, defaults and types in its
signature (keyword-only), units and meanings in its docstring's ``Args:``
section, one entry per parameter, the unit in brackets (``dx: particle
spacing [m].``; ``[-]`` for a pure number). :meth:`Case.parameters` reads
both, and the command line (``sphflow run NAME --help``) is derived from it.
A parameter whose default is None is derived from the others: its entry says
how ("default 2 width").
"""

from __future__ import annotations

import inspect
import re
import types
import typing
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping, Optional, Union

if TYPE_CHECKING:
    from ..runner import Probe
    from ..validation.result import CaseResult
    from .scene import Scene

_ENTRY = re.compile(r"^(\s*)([A-Za-z_]\w*|\*\*\w+|\*\w+):\s*(.*)$")
_UNIT = re.compile(r"\[([^\]]+)\]")


@dataclass(frozen=True)
class Parameter:
    """One keyword of a builder: ``kind`` (float, int or str), ``default``
    (None: derived, see ``doc``), ``unit`` ("-" for a pure number), ``doc``
    (the docstring's text, the unit in it) and ``choices`` (None: any value)."""

    name: str
    kind: type
    default: Any
    unit: str
    doc: str
    choices: Optional[tuple] = None

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    def help(self) -> str:
        """The command line's help: the text with its unit, the choices and the default."""
        text = self.doc.replace("``", "").rstrip(".")
        if self.choices:
            text += "; one of " + ", ".join(str(c) for c in self.choices)
        if self.default is not None:
            text += f" (default {self.default:g})" if isinstance(self.default, float) else f" (default {self.default})"
        return text.replace("%", "%%")


@dataclass(frozen=True)
class ValidationGroup:
    """Rows of the validation report: ``run(out_dir, quick, *,
    scheduler=None, threads_per_run=None)`` returns them (and writes its
    charts into out_dir), its runs tasks on the sweep engine (the Dask
    scheduler at ``scheduler``, or a LocalCluster of its own). ``name`` is
    the group's name in ``sphflow validate --only``; cases sharing a chart
    share a group."""

    name: str
    run: Callable[..., "list[CaseResult]"]


def _no_probes(scene: "Scene") -> "list[Probe]":
    return []


def _no_errors(summary: dict[str, Any]) -> dict[str, float]:
    return {}


@dataclass(frozen=True)
class Case:
    """A built-in case.

    name: its name on the command line ("dam-break").
    builder: returns the Scene; keyword-only parameters, declared as the module doc says.
    t_end: default simulated time of ``sphflow run NAME`` [s].
    summary: one line for ``sphflow scenes``.
    outputs: files a run writes besides the frames, summary.json and final.png.
    probes: the probes a run of ``scene`` samples (they write ``outputs``).
    validation: its rows of the validation report, if any.
    errors: a run's errors against the case's reference, from its summary
        ({name: error}, each a non-negative number, smaller is better; empty
        where the case has no reference). Studies (sphflow.sweep) chart them.
    t_end_parameter: the builder parameter that sizes the scene for the
        run's end time [s] (free fall's fall_time: the room to fall), if any;
        see :meth:`options_for`.
    solver_defaults: the solver settings the builder chooses other than the
        core's defaults ({name: value}); the command line's help shows them.
    """

    name: str
    builder: Callable[..., "Scene"]
    t_end: float
    summary: str
    outputs: tuple[str, ...] = ()
    probes: Callable[["Scene"], "list[Probe]"] = _no_probes
    validation: Optional[ValidationGroup] = None
    errors: Callable[[dict[str, Any]], dict[str, float]] = _no_errors
    t_end_parameter: Optional[str] = None
    solver_defaults: Mapping[str, Any] = field(default_factory=dict)

    def options_for(self, t_end: float, options: dict[str, Any]) -> dict[str, Any]:
        """The builder's options for a run to ``t_end`` [s]: the
        ``t_end_parameter`` follows t_end unless given; given, it must be at
        least t_end (a ValueError says so: the run would leave its domain)."""
        name = self.t_end_parameter
        if name is None or not (isinstance(t_end, (int, float)) and 0 < t_end < float("inf")):
            return options  # nothing to size, or a bad t_end the run refuses by name
        given = options.get(name)
        if given is None:
            return {**options, name: float(t_end)}
        flag = "--" + name.replace("_", "-")
        if isinstance(given, (int, float)) and t_end > given:
            raise ValueError(f"--t-end: {t_end:g} s is past {flag} {given:g} s, the time the domain leaves room for; "
                             f"leave {flag} out (it follows --t-end) or give it at least {t_end:g}")
        return options

    def parameters(self) -> list[Parameter]:
        """The builder's parameters, in signature order (see the module doc).

        Raises TypeError naming the parameter if one is positional, has no
        default, or lacks its docstring entry or its unit.
        """
        return builder_parameters(self.builder)

    def run_parameters(self) -> list[Parameter]:
        """Every keyword of :meth:`build`: the builder's parameters, then the
        ensemble member's (:data:`MEMBER_PARAMETERS`)."""
        return self.parameters() + list(MEMBER_PARAMETERS)

    def build(self, **keywords: Any) -> "Scene":
        """The builder's scene for ``keywords``; with ``perturb`` > 0, the
        ensemble member of ``seed`` (:meth:`Scene.perturbed`)."""
        from .scene import check_perturbation

        perturb, seed = check_perturbation(keywords.pop("perturb", 0.0), "perturb"), keywords.pop("seed", 0)
        if perturb == 0.0 and seed != 0:
            raise ValueError(f"seed: {seed} has no effect without perturb > 0 (the ensemble member's displacement)")
        scene = self.builder(**keywords)
        return scene.perturbed(perturb, seed) if perturb else scene


#: The keywords of an ensemble member, which any case takes besides its
#: builder's: a first-impact peak, say, is one draw from a distribution that
#: perturbations far below the resolution sample.
MEMBER_PARAMETERS = (
    Parameter("perturb", float, 0.0, "dx", "an ensemble member: displace each fluid particle by an independent uniform offset "
              "of up to this many spacings along each axis, below 0.5 [dx]"),
    Parameter("seed", int, 0, "-", "the ensemble member's random seed, with perturb [-]"),
)


def docstring_args(doc: Optional[str]) -> dict[str, str]:
    """The entries of a docstring's ``Args:`` section: {name: text}, the text
    of continuation lines (indented deeper) joined with single spaces."""
    lines = inspect.cleandoc(doc or "").splitlines()
    try:
        start = next(k for k, line in enumerate(lines) if line.strip() == "Args:")
    except StopIteration:
        return {}
    entries: dict[str, str] = {}
    indent: Optional[int] = None
    name: Optional[str] = None
    for line in lines[start + 1:]:
        if not line.strip():
            name = None
            continue
        depth = len(line) - len(line.lstrip())
        if indent is None:
            indent = depth
        if depth < indent or depth == 0:
            break
        match = _ENTRY.match(line)
        if depth == indent and match:
            name = match.group(2)
            entries[name] = match.group(3).strip()
        elif name is not None and depth > indent:
            entries[name] += " " + line.strip()
    return entries


def _kind(annotation: Any) -> tuple[type, Optional[tuple]]:
    """(type, choices) of an annotation: float, int, str, Optional[...] or Literal[...]."""
    origin = typing.get_origin(annotation)
    if origin in (Union, types.UnionType):
        inner = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(inner) == 1:
            return _kind(inner[0])
    if origin is typing.Literal:
        choices = typing.get_args(annotation)
        return type(choices[0]), tuple(choices)
    if annotation in (float, int, str):
        return annotation, None
    raise TypeError(f"unsupported parameter annotation {annotation!r}: use float, int, str, Optional[...] or Literal[...]")


def builder_parameters(builder: Callable[..., Any]) -> list[Parameter]:
    """The parameters of ``builder`` (see the module doc); ``**solver_options`` is not one."""
    where = getattr(builder, "__qualname__", repr(builder))
    hints = typing.get_type_hints(builder)
    docs = docstring_args(builder.__doc__)
    out = []
    for p in inspect.signature(builder).parameters.values():
        if p.kind is inspect.Parameter.VAR_KEYWORD:
            continue
        if p.kind is not inspect.Parameter.KEYWORD_ONLY:
            raise TypeError(f"{where}: parameter {p.name!r} must be keyword-only")
        if p.default is inspect.Parameter.empty:
            raise TypeError(f"{where}: parameter {p.name!r} needs a default")
        doc = docs.get(p.name)
        if not doc:
            raise TypeError(f"{where}: parameter {p.name!r} has no entry in the docstring's Args section")
        unit = _UNIT.search(doc)
        if unit is None:
            raise TypeError(f"{where}: the docstring entry of {p.name!r} gives no unit in brackets (e.g. [m], [-])")
        if p.default is None and "default" not in doc:
            raise TypeError(f"{where}: the docstring entry of {p.name!r} must say what its default (None) means")
        if p.name not in hints:
            raise TypeError(f"{where}: parameter {p.name!r} has no type annotation")
        kind, choices = _kind(hints[p.name])
        out.append(Parameter(p.name, kind, p.default, unit.group(1), doc, choices))
    return out
