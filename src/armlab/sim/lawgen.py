"""Compile a controller's law, written by name, into the flat form the loop runs.

A law is a plain Python function of one argument, the *context* ``c`` (its fields are
listed in :mod:`armlab.control._law`)::

    def law(c):
        for j in c.joints:
            e = c.q_ref[j] - c.q[j]
            c.s[j] = c.qd_ref[j] - c.qd[j] + c.p.lam[j] * e
        ...

This module rewrites it, once per controller class (and per value of its ``static``
parameters), into a numba function ``law(W, i, t, Tc)`` that reads and writes the loop's
block workspace ``W`` (see :mod:`armlab.sim.loop`) at rows fixed by the controller's
declaration (:func:`armlab.control.params.param_layout`).  The rewrite is what makes
by-name access free: every ``c.p.K[j]`` becomes one load from a constant row.

Joint loops are unrolled.  Inside ``for j in c.joints:`` (or ``c.thetas``, the base
parameters of the regressor) every local variable the body assigns is *per joint*: ``e``
in the example is a vector over the joints, read elsewhere as ``e[j]`` or ``e[0]``.  The
nominal-model helpers (``c.nominal.torque(a)``, ...) take and return such vectors.  No
name of the law ends in a joint number, so the same law runs unchanged on an arm with
more joints.

Every mistake the rewrite can see is a :class:`LawError` naming the law's file and line:
an unknown field, a parameter or state that is not declared, a write to a measurement, a
per-joint value used without an index, ``return`` of a value.
"""

from __future__ import annotations

import ast
import difflib
import inspect
import math
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from armlab.control.params import N_NOMINAL_ROWS, Layout, ParamSpec, StateSpec
from armlab.errors import ArmlabError
from armlab.sim import loop as L

N_THETA = 5  # base parameters of the two-link regressor (thesis eq. 5.5)

# measurement, reference and output vectors: workspace row of joint 0 and the row step
MEASURED = {
    "q": (L._Q1, 1), "qd": (L._W1, 1), "sin_q": (L._S1, 2), "cos_q": (L._C1, 2),
    "q_ref": (L._REF, 1), "qd_ref": (L._REF + 2, 1), "qdd_ref": (L._REF + 4, 1),
    "tau_applied": (L._TAU1, 1),
}  # fmt: skip
OUTPUTS = {"tau": (L._UC, 1), "tau_sw": (L._OUT, 1), "s": (L._OUT + 2, 1),
           "d_est": (L._OUT + 4, 1)}  # fmt: skip
#: Value of an output the law does not write.
OUTPUT_DEFAULT = {"tau_sw": 0.0, "s": math.nan, "d_est": math.nan}
SCALARS = {"t": "t", "dt": "Tc"}
RANGES = ("joints", "thetas")
# nominal-model helpers: name -> (numba function name in armlab.sim.law_helpers,
# number of vector arguments (min, max), result shape)
HELPERS = {
    "torque": ("nominal_torque", (1, 2), ("joints",)),
    "gravity": ("nominal_gravity", (0, 0), ("joints",)),
    "friction": ("nominal_friction", (0, 0), ("joints",)),
    "solve": ("nominal_solve", (1, 1), ("joints",)),
    "mass_times": ("nominal_mass_times", (1, 1), ("joints",)),
    "regressor": ("nominal_regressor", (2, 2), ("joints", "thetas")),
}
CONTEXT_FIELDS = sorted(
    [*MEASURED, *OUTPUTS, *SCALARS, *RANGES, "p", "x", "nominal", "n_joints"]
)


class LawError(ArmlabError, ValueError):
    """A law uses the context in a way the loop cannot compile; names the file and line."""


@dataclass
class LawInfo:
    """What the rewrite learnt about a law (read by the conformance checker)."""

    params_read: dict[str, int] = field(default_factory=dict)  # name -> first line
    states_read: dict[str, int] = field(default_factory=dict)
    states_written: dict[str, int] = field(default_factory=dict)
    outputs_written: dict[str, int] = field(default_factory=dict)
    globals_used: set[str] = field(default_factory=set)


@dataclass
class GeneratedLaw:
    """The rewritten law: its source (a function ``law(W, i, t, Tc)``), the globals it
    needs, and what it reads and writes."""

    source: str
    globals: dict[str, Any]
    info: LawInfo
    filename: str
    func_name: str


def generate(
    func: Callable,
    params: dict[str, ParamSpec],
    states: dict[str, StateSpec],
    layout: Layout,
    *,
    n_joints: int = 2,
    static: dict[str, Any] | None = None,
) -> GeneratedLaw:
    """Rewrite ``func`` (a law of one argument) into the flat form; see the module notes.

    Parameters
    ----------
    func : callable
        The law, a plain Python function ``law(c)``.
    params, states : dict
        The controller's declarations (:func:`armlab.control.params.collect`).
    layout : Layout
        Their rows.
    n_joints : int
        Joints of the arm.
    static : dict, optional
        Values of the ``static`` choice parameters (compared at compile time).
    """
    try:
        src = textwrap.dedent(inspect.getsource(func))
        filename = inspect.getsourcefile(func) or "<law>"
        first_line = inspect.getsourcelines(func)[1]
    except (OSError, TypeError) as exc:
        name = getattr(func, "__name__", func)
        raise LawError(f"the source of law `{name}` cannot be read ({exc}); define it in "
                       f"a file or a notebook cell") from None  # fmt: skip
    tree = ast.parse(src)
    fn = next((n for n in tree.body if isinstance(n, ast.FunctionDef)), None)
    if fn is None:
        raise LawError(f"{filename}: law `{func.__name__}` is not a `def` function")
    ast.increment_lineno(tree, first_line - 1)
    rw = _Rewriter(filename, params, states, layout, n_joints, static or {})
    body = rw.function(fn)
    out = ast.FunctionDef(
        name="law",
        args=ast.arguments(posonlyargs=[], args=[ast.arg(a) for a in ("W", "i", "t", "Tc")],
                           kwonlyargs=[], kw_defaults=[], defaults=[]),
        body=body, decorator_list=[], returns=None, type_params=[],
    )  # fmt: skip
    module = ast.fix_missing_locations(ast.Module(body=[out], type_ignores=[]))
    code = _unparse_with_lines(module.body[0])
    g = getattr(func, "__globals__", {})
    used = {n: g[n] for n in sorted(rw.info.globals_used) if n in g}
    return GeneratedLaw(source=code, globals=used, info=rw.info, filename=filename,
                        func_name=func.__name__)  # fmt: skip


#: The comment that ends each generated statement: the line of the law it comes from.
LINE_TAG = "  # law line "


def _unparse_with_lines(fn: ast.FunctionDef) -> str:
    """The source of ``fn`` with each top-level statement tagged by its law's line."""
    head = ast.unparse(fn).splitlines()[0]
    lines = [head]
    for stmt in fn.body:
        text = textwrap.indent(ast.unparse(stmt), "    ").splitlines()
        text[0] += f"{LINE_TAG}{getattr(stmt, 'lineno', '?')}"
        lines.extend(text)
    return "\n".join(lines)


def law_line(generated_file: str, line: int) -> int | None:
    """The law's line for line ``line`` of a generated file (the last tag at or above it)."""
    try:
        text = Path(generated_file).read_text().splitlines()[: max(line, 0)]
    except OSError:
        return None
    for row in reversed(text):
        if LINE_TAG in row:
            tag = row.rsplit(LINE_TAG, 1)[1].strip()
            return int(tag) if tag.isdigit() else None
    return None


def _w(row: int | ast.expr) -> ast.Subscript:
    """``W[row, i]``."""
    r = ast.Constant(row) if isinstance(row, int) else row
    return ast.Subscript(value=ast.Name("W", ast.Load()),
                         slice=ast.Tuple([r, ast.Name("i", ast.Load())], ast.Load()),
                         ctx=ast.Load())  # fmt: skip


def _store(node: ast.expr) -> ast.expr:
    node.ctx = ast.Store()
    return node


def _is_attr(node: ast.AST, base: str, name: str | None = None) -> bool:
    return (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
            and node.value.id == base and (name is None or node.attr == name))  # fmt: skip


class _Rewriter:
    def __init__(self, filename, params, states, layout, n_joints, static):
        self.filename = filename
        self.params = params
        self.states = states
        self.layout = layout
        self.n = {"joints": n_joints, "thetas": N_THETA}
        self.static = static
        self.info = LawInfo()
        self.vectors: dict[str, tuple[str, ...]] = {}  # local name -> its index ranges
        self.scalars: set[str] = set()
        self.ctx = "c"
        self.tmp = 0

    # ---- errors -------------------------------------------------------------------
    def fail(self, node: ast.AST, msg: str) -> LawError:
        line = getattr(node, "lineno", "?")
        return LawError(f"{self.filename}:{line}: {msg}")

    def unknown(self, node, what: str, name: str, allowed) -> LawError:
        close = difflib.get_close_matches(name, list(allowed), n=1)
        hint = f"; did you mean `{close[0]}`?" if close else ""
        listed = ", ".join(sorted(allowed)) or "none"
        return self.fail(node, f"{what} `{name}` is not declared (declared: {listed}){hint}")

    # ---- the function -------------------------------------------------------------
    def function(self, fn: ast.FunctionDef) -> list[ast.stmt]:
        a = fn.args
        if len(a.args) != 1 or a.vararg or a.kwarg or a.kwonlyargs or a.posonlyargs:
            raise self.fail(fn, f"law `{fn.name}` must take exactly one argument, the "
                                f"context (`def {fn.name}(c):`)")  # fmt: skip
        self.ctx = a.args[0].arg
        self._find_vectors(fn.body, ())
        body = self.stmts(fn.body, {})
        if "tau" not in self.info.outputs_written:
            raise self.fail(fn, f"law `{fn.name}` never writes the torque `{self.ctx}.tau[j]`")
        for name, value in OUTPUT_DEFAULT.items():
            if name not in self.info.outputs_written:
                row, step = OUTPUTS[name]
                fill = (ast.Attribute(ast.Name("math", ast.Load()), "nan", ast.Load())
                        if math.isnan(value) else ast.Constant(value))  # fmt: skip
                for k in range(self.n["joints"]):
                    body.append(ast.Assign([_store(_w(row + step * k))], fill))
        return body or [ast.Pass()]

    def _loop_range(self, node: ast.For) -> str | None:
        it = node.iter
        if _is_attr(it, self.ctx) and it.attr in RANGES:
            return it.attr
        if (isinstance(it, ast.Call) and isinstance(it.func, ast.Name) and it.func.id == "range"
                and len(it.args) == 1 and _is_attr(it.args[0], self.ctx, "n_joints")):  # fmt: skip
            return "joints"
        return None

    def _find_vectors(self, stmts, ranges: tuple[str, ...]) -> None:
        """Names first assigned inside joint loops are vectors over those loops' ranges
        (per joint); names first assigned outside are scalars (e.g. a sum over joints)."""
        for s in stmts:
            if isinstance(s, ast.For):
                rng = self._loop_range(s)
                if rng is not None:
                    if not isinstance(s.target, ast.Name):
                        raise self.fail(s, "the loop variable of a joint loop must be a name")
                    self._find_vectors(s.body, (*ranges, rng))
                    continue
                self._find_vectors(s.body, ranges)
            elif isinstance(s, ast.If | ast.While):
                self._find_vectors(s.body, ranges)
                self._find_vectors(s.orelse, ranges)
            elif isinstance(s, ast.Assign | ast.AugAssign | ast.AnnAssign):
                targets = s.targets if isinstance(s, ast.Assign) else [s.target]
                helper = self._helper_of(s.value) if isinstance(s, ast.Assign) else None
                for t in targets:
                    for name in self._names(t):
                        if name in self.scalars:
                            continue  # first assigned outside joint loops: a scalar
                        if helper is not None and isinstance(t, ast.Name):
                            self.vectors[name] = HELPERS[helper][2]
                        elif ranges:
                            old = self.vectors.get(name)
                            if old is not None and old == ranges[:len(old)]:
                                continue  # an accumulator over an inner loop
                            if old is not None:
                                raise self.fail(s, f"`{name}` is assigned in loops over "
                                                f"different ranges {old} and {ranges}")
                            self.vectors[name] = ranges
                        elif name not in self.vectors:
                            self.scalars.add(name)

    @staticmethod
    def _names(t: ast.expr) -> list[str]:
        if isinstance(t, ast.Name):
            return [t.id]
        if isinstance(t, ast.Tuple):
            return [n for e in t.elts for n in _Rewriter._names(e)]
        return []

    def _helper_of(self, value) -> str | None:
        if (isinstance(value, ast.Call) and isinstance(value.func, ast.Attribute)
                and _is_attr(value.func.value, self.ctx, "nominal")):  # fmt: skip
            name = value.func.attr
            if name not in HELPERS:
                raise self.unknown(value, "nominal-model helper", name, HELPERS)
            return name
        return None

    # ---- statements ---------------------------------------------------------------
    def stmts(self, stmts, env) -> list[ast.stmt]:
        out: list[ast.stmt] = []
        for s in stmts:
            for new in self.stmt(s, env):  # the law's own line, for messages
                out.append(new if hasattr(new, "lineno") else ast.copy_location(new, s))
        return out

    def stmt(self, s: ast.stmt, env: dict) -> list[ast.stmt]:
        if isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant):
            return []  # docstring
        if isinstance(s, ast.For):
            rng = self._loop_range(s)
            if rng is None:
                return [ast.For(target=self.expr(s.target, env, store=True),
                                iter=self.expr(s.iter, env), body=self.stmts(s.body, env),
                                orelse=self.stmts(s.orelse, env))]  # fmt: skip
            if s.orelse:
                raise self.fail(s, "a joint loop cannot have an `else` clause")
            var = s.target.id
            out = []
            for k in range(self.n[rng]):
                out.extend(self.stmts(s.body, {**env, var: (rng, k)}))
            return out
        if isinstance(s, ast.Return):
            if s.value is not None:
                raise self.fail(s, "a law returns nothing: write its outputs, e.g. "
                                   f"`{self.ctx}.tau[j] = ...`")  # fmt: skip
            raise self.fail(s, "`return` is not allowed in a law (the loop needs every "
                               "output written on every sample)")  # fmt: skip
        if isinstance(s, ast.Assign):
            helper = self._helper_of(s.value)
            if helper is not None:
                return [self.helper_assign(s, helper, env)]
            value = self.expr(s.value, env)
            return [ast.Assign([self.expr(t, env, store=True) for t in s.targets], value)]
        if isinstance(s, ast.AugAssign):
            tgt = self.expr(s.target, env, store=True)
            return [ast.AugAssign(tgt, s.op, self.expr(s.value, env))]
        if isinstance(s, ast.AnnAssign):
            return self.stmt(ast.Assign([s.target], s.value, lineno=s.lineno), env)
        if isinstance(s, ast.If):
            test = self.expr(s.test, env)
            return [ast.If(test, self.stmts(s.body, env) or [ast.Pass()],
                           self.stmts(s.orelse, env))]  # fmt: skip
        if isinstance(s, ast.While):
            return [ast.While(self.expr(s.test, env), self.stmts(s.body, env) or [ast.Pass()],
                              self.stmts(s.orelse, env))]  # fmt: skip
        if isinstance(s, ast.Pass | ast.Break | ast.Continue):
            return [s]
        if isinstance(s, ast.Expr):
            return [ast.Expr(self.expr(s.value, env))]
        raise self.fail(s, f"`{type(s).__name__}` statements are not allowed in a law")

    def helper_assign(self, s: ast.Assign, helper: str, env) -> ast.stmt:
        call = s.value
        fname, (lo, hi), shape = HELPERS[helper]
        if call.keywords or not lo <= len(call.args) <= hi:
            want = f"{lo}" if lo == hi else f"{lo} or {hi}"
            raise self.fail(s, f"`{self.ctx}.nominal.{helper}` takes {want} vector "
                               f"argument(s), got {len(call.args)}")  # fmt: skip
        if len(s.targets) != 1 or not isinstance(s.targets[0], ast.Name):
            raise self.fail(s, f"assign `{self.ctx}.nominal.{helper}(...)` to one name")
        args = list(call.args)
        if helper == "torque" and len(args) == 1:
            args.append(ast.Attribute(ast.Name(self.ctx, ast.Load()), "qd", ast.Load()))
        flat: list[ast.expr] = []
        if helper == "torque":  # (a, v) -> the helper's order: v then a
            args = [args[1], args[0]]
        for a in args:
            flat.extend(self.vector_arg(a, env))
        name = s.targets[0].id
        elems = [ast.Name(self.vec_name(name, idx), ast.Store()) for idx in self.indices(shape)]
        self.info.globals_used.discard(name)
        call_node = ast.Call(ast.Name(fname, ast.Load()),
                             [ast.Name("W", ast.Load()), ast.Name("i", ast.Load()), *flat], [])
        return ast.Assign([ast.Tuple(elems, ast.Store())], call_node)

    def indices(self, shape):
        if len(shape) == 1:
            return [(k,) for k in range(self.n[shape[0]])]
        return [(a, b) for a in range(self.n[shape[0]]) for b in range(self.n[shape[1]])]

    def vector_arg(self, a: ast.expr, env) -> list[ast.expr]:
        """A per-joint argument of a helper as one expression per joint."""
        n = self.n["joints"]
        if isinstance(a, ast.Name) and a.id in self.vectors:
            if self.vectors[a.id] != ("joints",):
                raise self.fail(a, f"`{a.id}` is not a vector over the joints")
            return [ast.Name(self.vec_name(a.id, (k,)), ast.Load()) for k in range(n)]
        if _is_attr(a, self.ctx) and a.attr in MEASURED:
            row, step = MEASURED[a.attr]
            return [_w(row + step * k) for k in range(n)]
        for group, specs, rows, base, book in (
            ("p", self.params, self.layout.params, L._CP, self.info.params_read),
            ("x", self.states, self.layout.states, L._CS, self.info.states_read),
        ):  # a declared per-joint parameter or state, whole
            if isinstance(a, ast.Attribute) and _is_attr(a.value, self.ctx, group):
                spec = specs.get(a.attr)
                if spec is not None and spec.kind == "joint":
                    book.setdefault(a.attr, a.lineno)
                    return [_w(base + rows[a.attr][0] + k) for k in range(n)]
        # anything else: a scalar expression used for every joint
        return [self.expr(a, env) for _ in range(n)]

    # ---- expressions --------------------------------------------------------------
    def vec_name(self, name: str, idx: tuple[int, ...]) -> str:
        return name + "__" + "_".join(str(k) for k in idx)

    def static_index(self, node: ast.expr, env) -> int:
        """Evaluate an index made of integers and joint-loop variables."""
        if isinstance(node, ast.Constant) and isinstance(node.value, int):
            return node.value
        if isinstance(node, ast.Name) and node.id in env:
            return env[node.id][1]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return -self.static_index(node.operand, env)
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add | ast.Sub | ast.Mult):
            a = self.static_index(node.left, env)
            b = self.static_index(node.right, env)
            return a + b if isinstance(node.op, ast.Add) else (
                a - b if isinstance(node.op, ast.Sub) else a * b)
        raise self.fail(node, "a joint index must be a joint-loop variable or a whole number "
                              f"(got `{ast.unparse(node)}`)")  # fmt: skip

    def check_index(self, node, k: int, n: int, what: str) -> int:
        if not 0 <= k < n:
            raise self.fail(node, f"index {k} of `{what}` is out of range (0..{n - 1})")
        return k

    def expr(self, e: ast.expr, env: dict, store: bool = False) -> ast.expr:
        ctx_name = self.ctx
        if isinstance(e, ast.Name):
            if e.id == ctx_name:
                raise self.fail(e, f"the context `{ctx_name}` can only be used as "
                                   f"`{ctx_name}.<field>`")  # fmt: skip
            if e.id in env:
                if store:
                    raise self.fail(e, f"joint-loop variable `{e.id}` cannot be assigned")
                return ast.Constant(env[e.id][1])
            if e.id in self.vectors:
                ranges = self.vectors[e.id]
                idx = []
                for rng in ranges:
                    var = [v for v, (r, _) in env.items() if r == rng]
                    if not var:
                        raise self.fail(e, f"`{e.id}` is a per-joint value (a vector over "
                                           f"`{ctx_name}.{rng}`): index it, e.g. "
                                           f"`{e.id}[0]`")  # fmt: skip
                    idx.append(env[var[-1]][1])
                return ast.Name(self.vec_name(e.id, tuple(idx)), ast.Store() if store
                                else ast.Load())  # fmt: skip
            if not store and e.id not in self.scalars:
                self.info.globals_used.add(e.id)
            return ast.Name(e.id, ast.Store() if store else ast.Load())
        if isinstance(e, ast.Subscript):
            return self.subscript(e, env, store)
        if isinstance(e, ast.Attribute):
            return self.attribute(e, env, store)
        if isinstance(e, ast.Compare):
            return self.compare(e, env)
        if isinstance(e, ast.Tuple) and store:
            return ast.Tuple([self.expr(x, env, store=True) for x in e.elts], ast.Store())
        if isinstance(e, ast.Lambda | ast.ListComp | ast.DictComp | ast.SetComp
                      | ast.GeneratorExp | ast.Await | ast.Yield | ast.YieldFrom):  # fmt: skip
            raise self.fail(e, f"`{type(e).__name__}` is not allowed in a law")
        if isinstance(e, ast.Call) and self._helper_of(e) is not None:
            raise self.fail(e, f"assign `{ast.unparse(e)}` to a name first (it is a vector)")
        # generic: rewrite children
        new = type(e)()
        for fname, value in ast.iter_fields(e):
            if isinstance(value, list):
                setattr(new, fname, [self.expr(v, env) if isinstance(v, ast.expr)
                                     else self._generic(v, env) for v in value])  # fmt: skip
            elif isinstance(value, ast.expr):
                setattr(new, fname, self.expr(value, env))
            else:
                setattr(new, fname, value)
        return ast.copy_location(new, e)

    def _generic(self, v, env):
        if isinstance(v, ast.keyword):
            return ast.keyword(v.arg, self.expr(v.value, env))
        return v

    def compare(self, e: ast.Compare, env) -> ast.expr:
        """``c.p.switch == "sat"``: a choice compared by name (at compile time if static)."""
        left = e.left
        if (len(e.ops) == 1 and isinstance(e.ops[0], ast.Eq | ast.NotEq)
                and isinstance(left, ast.Attribute) and _is_attr(left.value, self.ctx, "p")
                and isinstance(e.comparators[0], ast.Constant)):  # fmt: skip
            spec = self.params.get(left.attr)
            value = e.comparators[0].value
            if spec is not None and spec.choices is not None:
                if value not in spec.choices:
                    listed = ", ".join(map(repr, spec.choices))
                    raise self.fail(e, f"`{left.attr}` has no choice {value!r} (choices: "
                                       f"{listed})")  # fmt: skip
                self.info.params_read.setdefault(left.attr, e.lineno)
                eq = isinstance(e.ops[0], ast.Eq)
                if left.attr in self.static:
                    return ast.Constant((self.static[left.attr] == value) == eq)
                return ast.Compare(self.expr(left, env), [e.ops[0]],
                                   [ast.Constant(float(spec.choices.index(value)))])  # fmt: skip
        return ast.Compare(self.expr(left, env), list(e.ops),
                           [self.expr(c, env) for c in e.comparators])  # fmt: skip

    def attribute(self, e: ast.Attribute, env, store: bool) -> ast.expr:
        c = self.ctx
        if _is_attr(e.value, c):
            group = e.value.attr
            if group == "p":
                return self.param_ref(e, e.attr, None, env, store)
            if group == "x":
                return self.state_ref(e, e.attr, None, env, store)
            if group == "nominal":
                if e.attr == "g":
                    return _w(L._CP + 9)
                raise self.unknown(e, "nominal-model field", e.attr, ["g", "theta", *HELPERS])
        if _is_attr(e, c):
            name = e.attr
            if store:
                raise self.fail(e, f"`{c}.{name}` cannot be assigned")
            if name in SCALARS:
                return ast.Name(SCALARS[name], ast.Load())
            if name == "n_joints":
                return ast.Constant(self.n["joints"])
            if name in MEASURED or name in OUTPUTS:
                raise self.fail(e, f"`{c}.{name}` is a vector over the joints: index it, "
                                   f"e.g. `{c}.{name}[j]`")  # fmt: skip
            if name in RANGES:
                raise self.fail(e, f"`{c}.{name}` can only be looped over (`for j in "
                                   f"{c}.{name}:`)")  # fmt: skip
            if name in ("p", "x", "nominal"):
                raise self.fail(e, f"`{c}.{name}` must be followed by a name, e.g. "
                                   f"`{c}.{name}.<name>`")  # fmt: skip
            raise self.unknown(e, "context field", name, CONTEXT_FIELDS)
        return ast.Attribute(self.expr(e.value, env), e.attr,
                             ast.Store() if store else ast.Load())  # fmt: skip

    def subscript(self, e: ast.Subscript, env, store: bool) -> ast.expr:
        c = self.ctx
        base = e.value
        idx_nodes = e.slice.elts if isinstance(e.slice, ast.Tuple) else [e.slice]
        if _is_attr(base, c):
            name = base.attr
            n = self.n["joints"]
            if name in MEASURED:
                if store:
                    raise self.fail(e, f"`{c}.{name}` is a measurement; a law cannot write it")
                row, step = MEASURED[name]
                k = self.check_index(e, self.static_index(idx_nodes[0], env), n, f"{c}.{name}")
                return _w(row + step * k)
            if name in OUTPUTS:
                if not store:
                    raise self.fail(e, f"`{c}.{name}` is an output; keep the value in a local "
                                       f"to read it again")  # fmt: skip
                row, step = OUTPUTS[name]
                k = self.check_index(e, self.static_index(idx_nodes[0], env), n, f"{c}.{name}")
                self.info.outputs_written.setdefault(name, e.lineno)
                return _store(_w(row + step * k))
            return self.attribute(base, env, store)  # raises the right message
        if isinstance(base, ast.Attribute) and _is_attr(base.value, c, "p"):
            return self.param_ref(e, base.attr, idx_nodes, env, store)
        if isinstance(base, ast.Attribute) and _is_attr(base.value, c, "x"):
            return self.state_ref(e, base.attr, idx_nodes, env, store)
        if isinstance(base, ast.Attribute) and _is_attr(base.value, c, "nominal"):
            if base.attr != "theta":
                raise self.unknown(e, "nominal-model vector", base.attr, ["theta"])
            k = self.check_index(e, self.static_index(idx_nodes[0], env), N_THETA,
                                 "nominal.theta")  # fmt: skip
            return _w(L._CP + 10 + k)
        if isinstance(base, ast.Name) and base.id in self.vectors:
            ranges = self.vectors[base.id]
            if len(idx_nodes) != len(ranges):
                raise self.fail(e, f"`{base.id}` has {len(ranges)} index(es) "
                                   f"({', '.join(ranges)}), got {len(idx_nodes)}")  # fmt: skip
            idx = tuple(self.check_index(e, self.static_index(x, env), self.n[r], base.id)
                        for x, r in zip(idx_nodes, ranges, strict=True))  # fmt: skip
            return ast.Name(self.vec_name(base.id, idx), ast.Store() if store else ast.Load())
        return ast.Subscript(self.expr(base, env), self.expr(e.slice, env),
                             ast.Store() if store else ast.Load())  # fmt: skip

    def _rows(self, node, what, spec, first, idx_nodes, env) -> int:
        if spec.kind in ("joint", "vector"):
            if idx_nodes is None:
                raise self.fail(node, f"{what} `{spec.name}` is a vector: index it, e.g. "
                                      f"`{spec.name}[j]`")  # fmt: skip
            n = spec.n_rows(self.n["joints"])
            k = self.check_index(node, self.static_index(idx_nodes[0], env), n, spec.name)
            return first + k
        if idx_nodes is not None:
            raise self.fail(node, f"{what} `{spec.name}` is a scalar: it takes no index")
        return first

    def param_ref(self, node, name, idx_nodes, env, store) -> ast.expr:
        spec = self.params.get(name)
        if spec is None:
            raise self.unknown(node, "parameter", name, self.params)
        if store:
            raise self.fail(node, f"parameter `{name}` is read-only in a law (declare a "
                                  f"`state` for values the law changes)")  # fmt: skip
        if name in self.static:
            raise self.fail(node, f"static parameter `{name}` can only be compared with one "
                                  f"of its choices (`{self.ctx}.p.{name} == ...`)")  # fmt: skip
        self.info.params_read.setdefault(name, node.lineno)
        row = self._rows(node, "parameter", spec, self.layout.params[name][0], idx_nodes, env)
        return _w(L._CP + row)

    def state_ref(self, node, name, idx_nodes, env, store) -> ast.expr:
        spec = self.states.get(name)
        if spec is None:
            raise self.unknown(node, "state", name, self.states)
        book = self.info.states_written if store else self.info.states_read
        book.setdefault(name, node.lineno)
        row = self._rows(node, "state", spec, self.layout.states[name][0], idx_nodes, env)
        w = _w(L._CS + row)
        return _store(w) if store else w


assert N_NOMINAL_ROWS == 15  # rows 0-8 plant, 9 g, 10-14 theta: law_helpers reads them
