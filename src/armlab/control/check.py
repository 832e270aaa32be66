"""The conformance checker of controllers (as Gymnasium's ``env_checker``), for everyone.

:func:`check_controller` runs on a built-in name, a controller class or an instance, and
returns one finding per problem, each one line naming the parameter, the state or the line
of the law.  It checks what the compiled loop needs and the mistakes users make:

* the declaration: a ``name``, a citation of the law's source, parameter rows that the
  loop holds, defaults that validate, a frozen and hashable instance;
* the law: that armlab can rewrite and compile it (a plain function of the context, not a
  numba function; helpers it calls compiled with ``inline="always"``; no builtin
  ``min`` / ``max``), every declared parameter read (by the law or by the class's other
  methods), no undeclared state or measurement written (the rewrite names the line);
* its behaviour on the seven thesis cases: finite torque and state, equal results for
  equal inputs, the controller object unchanged by a run, state reset between runs, and
  each run of a batch equal to the same run alone.

``armlab check-controller FILE`` prints the findings of every controller in a file.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import re
import sys
import textwrap
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armlab.control.base import Controller, controller_class

CITATION = re.compile(r"(19|20)\d\d|[Tt]hesis|doi|arXiv|https?://")
#: Duration (s) of the simulated thesis cases.
T_CHECK = 1.0


@dataclass(frozen=True)
class Finding:
    """One problem: which check found it and a one-line message."""

    check: str
    message: str

    def __str__(self) -> str:
        return f"{self.check}: {self.message}"


@dataclass
class Report:
    """The findings of :func:`check_controller` for one controller class."""

    name: str
    findings: list[Finding] = field(default_factory=list)
    checks: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """No finding."""
        return not self.findings

    def add(self, check: str, message: str) -> None:
        self.findings.append(Finding(check, message))

    def __str__(self) -> str:
        if self.ok:
            return f"{self.name}: ok ({len(self.checks)} checks)"
        return "\n".join(f"{self.name}: {f}" for f in self.findings)


def check_controller(obj: str | type[Controller] | Controller, *,
                     simulate: bool = True) -> Report:  # fmt: skip
    """Check a controller for what the compiled loop needs and for common mistakes.

    Parameters
    ----------
    obj : str, Controller subclass or Controller
        A registered name, a class, or an instance (its parameters are used).
    simulate : bool
        Also run the thesis cases (finite torque, determinism, batch = single).

    Returns
    -------
    Report
        ``report.ok`` is True when nothing was found; ``str(report)`` prints one line per
        finding.
    """
    if isinstance(obj, str):
        cls = controller_class(obj)
        inst = None
    elif isinstance(obj, Controller):
        cls, inst = type(obj), obj
    elif isinstance(obj, type) and issubclass(obj, Controller):
        cls, inst = obj, None
    else:
        raise TypeError(f"check_controller takes a name, a Controller class or instance, "
                        f"got {obj!r}")  # fmt: skip
    rep = Report(cls.name or cls.__name__)
    inst = _declaration(cls, inst, rep)
    if inst is None:
        return rep
    info = _law(cls, inst, rep)
    if info is not None and simulate:
        _behaviour(inst, rep)
    return rep


# ---- the declaration ------------------------------------------------------------------
def _declaration(cls, inst, rep: Report) -> Controller | None:
    from armlab.sim import loop as L

    rep.checks.append("declaration")
    if not cls.name:
        rep.add("declaration", f"class `{cls.__name__}` has no `name`")
    doc = (sys.modules[cls.__module__].__doc__ or "") + (cls.__doc__ or "")
    if not CITATION.search(doc):
        rep.add("citation", f"neither `{cls.__name__}` nor its module's docstring cites the "
                            f"source of the law (a paper with its year, a DOI or the thesis "
                            f"section)")  # fmt: skip
    law = getattr(cls, "law", None)
    if law is None:
        rep.add("law", f"`{cls.__name__}` has no `law(c)` function")
        return None
    if hasattr(law, "py_func"):
        rep.add("law", f"`{cls.__name__}.law` is a numba function: write it as a plain "
                       f"`def law(c):`; armlab rewrites and compiles it into the loop "
                       f"itself (the loop needs it inlined, its rows fixed at compile "
                       f"time)")  # fmt: skip
        return None
    try:
        inst = inst if inst is not None else cls()
    except Exception as exc:  # noqa: BLE001 - report any failure of the defaults
        rep.add("defaults", f"`{cls.__name__}()` fails with its defaults: {exc}")
        return None
    try:
        hash(inst)
    except TypeError as exc:
        rep.add("declaration", f"instances must be hashable (frozen): {exc}")
    row = np.asarray(inst.param_row(), dtype=float)
    rows = row.size
    if rows > L.CP_MAX:
        rep.add("declaration", f"{rows} parameter rows; the loop holds at most {L.CP_MAX}")
    if not np.all(np.isfinite(row[:15])):
        rep.add("declaration", "the nominal arm's rows are not finite")
    if cls.layout.n_state_rows > L.CS_MAX:
        rep.add("declaration", f"{cls.layout.n_state_rows} state rows; the loop holds at "
                               f"most {L.CS_MAX}")  # fmt: skip
    ref0 = np.array([0.5, 0.2, 0.0, -0.4, -0.3, 0.0])
    try:
        x0 = np.asarray(inst.initial_state(np.zeros(2), np.zeros(2), ref0), dtype=float)
    except Exception as exc:  # noqa: BLE001
        rep.add("initial_state", f"fails: {type(exc).__name__}: {exc}")
        return None
    if x0.shape != (cls.layout.n_state_rows,):
        n = cls.layout.n_state_rows
        rep.add("initial_state", f"returns shape {x0.shape}, the declared states need "
                                 f"({n},); use self.state_vector()")  # fmt: skip
    elif not np.all(np.isfinite(x0)):
        rep.add("initial_state", "returns non-finite values")
    if np.asarray(inst.boundary(), dtype=float).shape != (2,):
        rep.add("boundary", "boundary() must return one width per joint")
    rate = inst.loop_rate()
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        rep.add("loop_rate", f"loop_rate() must be a finite rate > 0 or None, got {rate!r}")
    try:
        again = cls.from_params(inst.nominal, **{k: v for k, v in inst.to_dict().items()
                                                 if k != "type"})  # fmt: skip
        if again != inst:
            rep.add("declaration", "to_dict() does not round-trip through from_params()")
    except Exception as exc:  # noqa: BLE001
        rep.add("declaration", f"to_dict() does not round-trip: {exc}")
    return inst


# ---- the law --------------------------------------------------------------------------
def _law(cls, inst, rep: Report):
    from armlab.sim import lawgen
    from armlab.sim.kernels import law_module

    rep.checks.append("law")
    static = dict(inst.compiled_law().static)
    try:
        gen = lawgen.generate(cls.law, cls.params, cls.states, cls.layout, static=static)
    except lawgen.LawError as exc:
        rep.add("law", str(exc))
        return None
    fn = cls.law
    lines, first = inspect.getsourcelines(fn)
    fname = inspect.getsourcefile(fn)
    for node in ast.walk(ast.parse(textwrap.dedent("".join(lines)))):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id in ("min", "max")):  # fmt: skip
            rep.add("law", f"{fname}:{first + node.lineno - 1}: builtin {node.func.id} "
                           f"compiles to a call that keeps the loop scalar; use "
                           f"armlab.control.functions.fmin / fmax / clip")  # fmt: skip
    g = getattr(fn, "__globals__", {})
    for name in sorted(gen.info.globals_used):
        if name not in g:
            if not hasattr(__builtins__, name) and name not in dir(__import__("builtins")):
                rep.add("law", f"{fname}: the law uses `{name}`, which its module does not "
                               f"define")  # fmt: skip
            continue
        _check_global(name, g[name], fname, rep)
    # parameters never read (by the law or by another method of the class)
    methods = "".join(_source(m) for n, m in _methods(cls) if n != "law")
    for pname in cls.params:
        if pname in gen.info.params_read:
            continue
        if re.search(rf"self\.{re.escape(pname)}\b", methods):
            continue
        rep.add("parameter", f"parameter `{pname}` is declared but never read by the law "
                             f"nor by the class's methods")  # fmt: skip
    # states the law never writes and initial_state never sets: always their start value
    for sname in cls.states:
        if sname in gen.info.states_written:
            continue
        if re.search(rf"\b{re.escape(sname)}\s*=", _source(cls.initial_state)):
            continue
        rep.add("state", f"state `{sname}` is never written by the law nor set by "
                         f"initial_state(): it is always 0")  # fmt: skip
    try:
        law_module(inst.compiled_law())
    except lawgen.LawError as exc:  # numba's typing error, on the law's line
        rep.add("compile", str(exc))
        return None
    return gen.info


def _check_global(name: str, value: Any, fname: str | None, rep: Report) -> None:
    """A name the law reads from its module: a number, a module or an inlined numba
    function; anything else cannot be used by compiled code."""
    import types

    from numba.core.registry import CPUDispatcher

    if isinstance(value, types.ModuleType | bool | int | float):
        return
    if isinstance(value, tuple) and all(isinstance(v, int | float) for v in value):
        return
    if isinstance(value, CPUDispatcher):
        if value.targetoptions.get("inline") != "always":
            rep.add("law", f"{fname}: helper `{name}` is compiled without inline=\"always\": "
                           f"the loop calls it once per arm instead of inlining it, which "
                           f"stops the arm loop from vectorising; decorate it with "
                           f"armlab.numerics.inline_jit")  # fmt: skip
        return
    if callable(value):
        rep.add("law", f"{fname}: the law calls `{name}`, a plain Python function: compiled "
                       f"code can only call numba functions; decorate it with "
                       f"armlab.numerics.inline_jit")  # fmt: skip
        return
    rep.add("law", f"{fname}: the law reads `{name}` ({type(value).__name__}); compiled "
                   f"code can only read numbers, tuples of numbers, modules and numba "
                   f"functions")  # fmt: skip


def _methods(cls) -> Iterable[tuple[str, Any]]:
    for klass in cls.__mro__:
        if klass is Controller or klass is object:
            break
        for n, m in vars(klass).items():
            if inspect.isfunction(m) or isinstance(m, property | staticmethod | classmethod):
                yield n, m


def _source(m: Any) -> str:
    m = m.fget if isinstance(m, property) else getattr(m, "__func__", m)
    try:
        return inspect.getsource(m)
    except (OSError, TypeError):
        return ""


# ---- behaviour on the thesis cases ----------------------------------------------------
def _behaviour(inst: Controller, rep: Report) -> None:
    from armlab.scenarios import THESIS_CASES, load_scenario
    from armlab.sim import SimConfig, simulate_batch

    rep.checks.append("behaviour")
    cfg = SimConfig(t_final=T_CHECK, transient=T_CHECK / 2)
    runs = []
    for case in THESIS_CASES:
        run = load_scenario(case).to_run()
        params = {k: v for k, v in inst.to_dict().items() if k != "type"}
        ctrl = type(inst).from_params(run.controller.nominal, **params)
        runs.append(dataclasses.replace(run, controller=ctrl))
    before = [(r.controller.to_dict(), r.controller.param_row().copy()) for r in runs]
    try:
        out = simulate_batch(runs, cfg, record_stride=10, warn=False)
    except Exception as exc:  # noqa: BLE001
        rep.add("simulate", f"the thesis cases do not run: {type(exc).__name__}: {exc}")
        return
    for k, case in enumerate(THESIS_CASES):
        if out.status[k] != 0:
            rep.add("finite", f"{case}: {out.message(k)}")
            continue
        tau = out.trajectories[6:8, :, k]
        if not np.all(np.isfinite(tau)):
            t_bad = out.t[np.nonzero(~np.all(np.isfinite(tau), axis=0))[0][0]]
            rep.add("finite", f"{case}: non-finite torque from t = {t_bad:g} s")
        if not np.all(np.isfinite(out.final_controller_state[:, k])):
            rep.add("finite", f"{case}: non-finite controller state at the end")
    for r, (d, row) in zip(runs, before, strict=True):
        if r.controller.to_dict() != d or not np.array_equal(r.controller.param_row(), row):
            rep.add("mutation", "running changed the controller's parameters")
            break
    # a batch of two equals each run alone, and equal inputs give equal results
    pair_idx = [1, 6]
    pair = simulate_batch([runs[i] for i in pair_idx], cfg, warn=False)
    for j, i in enumerate(pair_idx):
        single = simulate_batch([runs[i]], cfg, warn=False)
        again = simulate_batch([runs[i]], cfg, warn=False)
        for key, v in single.metrics.items():
            if not np.array_equal(v[0], again.metrics[key][0], equal_nan=True):
                rep.add("determinism", f"{THESIS_CASES[i]}: `{key}` differs between two "
                                       f"equal runs (state not reset?)")  # fmt: skip
                break
            if not np.array_equal(v[0], pair.metrics[key][j], equal_nan=True):
                rep.add("batch", f"{THESIS_CASES[i]}: `{key}` differs in a batch from the "
                                 f"run alone (the law reads another arm's data?)")  # fmt: skip
                break
