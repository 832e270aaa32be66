"""Safe arithmetic expressions in one or more variables, with exact derivatives.

Expressions such as ``"0.2 + 0.3*cos(t)"`` or ``"8*sin(t)"`` describe references and
disturbances in scenario files.  They are parsed **without** ``eval``: the text is parsed
by :mod:`ast` and every node is checked against a strict allow-list, then converted node by
node into a small immutable expression tree of this module.  The tree is evaluated by
walking it with NumPy (vectorised, no ``eval``, no ``lambdify``) and differentiated
symbolically by the usual rules.

The language
------------
* numbers: ``int`` and ``float`` literals (``2``, ``0.5``, ``1e-3``); no complex, no
  booleans, no strings;
* the variables given to :func:`parse_expression` (default only ``t``, the time in s);
* the constants ``pi`` and ``e``;
* the binary operators ``+ - * / **`` and the unary ``+ -``; parentheses;
* calls, by name and with exactly one positional argument, of the functions
  ``sin cos tan exp log sqrt tanh sinh cosh atan`` (``arctan`` is an alias of ``atan``),
  ``abs`` and ``sign``.

Everything else (attribute access, subscripts, other names, keywords, lambdas,
comprehensions, comparisons, strings, ...) raises :class:`~armlab.errors.ExpressionError`
whose message quotes the expression, names the offending element and lists what is allowed.
The text may be at most :data:`MAX_LENGTH` characters long and nest at most
:data:`MAX_DEPTH` levels deep.

Notes on derivatives
--------------------
* ``u ** v`` is allowed with any operands.  A constant exponent ``c`` differentiates as
  ``c u**(c-1) u'``, a constant base ``b`` as ``b**v log(b) v'``; the general case uses
  ``u**v (v' log(u) + v u'/u)``, which is valid where ``u > 0``.
* ``abs(u)`` differentiates to ``sign(u) u'``; the derivative of ``sign(u)`` is taken as
  ``0`` (true everywhere except at ``u = 0``, where it does not exist).  Both are therefore
  exact only away from the kinks.
* Results are simplified as they are built (``0 * x -> 0``, ``1 * x -> x``, ``x + 0 -> x``,
  folding of constant sub-expressions, signs pulled into coefficients), so that repeated
  derivatives stay small.

Examples
--------
>>> from armlab.expr import parse_expression
>>> q = parse_expression("0.2 + 0.3*cos(t)")
>>> str(q.derivative())
'-0.3*sin(t)'
>>> float(q.evaluate(0.0))
0.5
"""

from __future__ import annotations

import ast
import keyword
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armlab.errors import ExpressionError

__all__ = [
    "CONSTANTS",
    "FUNCTIONS",
    "MAX_DEPTH",
    "MAX_LENGTH",
    "Expression",
    "parse_expression",
]

#: Longest accepted expression text, in characters.
MAX_LENGTH = 1000
#: Deepest accepted nesting of the parsed syntax tree.
MAX_DEPTH = 100

#: Named constants of the language.
CONSTANTS: dict[str, float] = {"pi": math.pi, "e": math.e}

# --------------------------------------------------------------------------------------
# The tree
# --------------------------------------------------------------------------------------


class Node:
    """Base class of the immutable expression-tree nodes (internal)."""

    __slots__ = ()


@dataclass(frozen=True, slots=True)
class Const(Node):
    """A finite real constant; ``name`` (``"pi"``, ``"e"``) only affects printing."""

    value: float
    name: str | None = field(default=None, compare=False)


@dataclass(frozen=True, slots=True)
class Var(Node):
    """A variable by name."""

    name: str


@dataclass(frozen=True, slots=True)
class Neg(Node):
    """Unary minus."""

    operand: Node


@dataclass(frozen=True, slots=True)
class BinOp(Node):
    """A binary operation; ``op`` is one of ``+ - * / **``."""

    op: str
    left: Node
    right: Node


@dataclass(frozen=True, slots=True)
class Call(Node):
    """A call of one of :data:`FUNCTIONS` (canonical name) on one argument."""

    func: str
    arg: Node


ZERO = Const(0.0)
ONE = Const(1.0)


def _const(value: float, name: str | None = None) -> Const:
    v = float(value)
    if v == 0.0:
        v = 0.0  # normalise -0.0
    return Const(v, name)


def _is(node: Node, value: float) -> bool:
    return isinstance(node, Const) and node.value == value


def _fold(fn: Callable[..., float], *args: float) -> Const | None:
    """Fold a constant operation; ``None`` where it fails or is not finite."""
    try:
        v = fn(*args)
    except (ArithmeticError, ValueError, TypeError):
        return None
    if isinstance(v, complex) or not math.isfinite(v):
        return None
    return _const(v)


# ---- simplifying constructors ------------------------------------------------------


def _neg(a: Node) -> Node:
    if isinstance(a, Const):
        return _const(-a.value)
    if isinstance(a, Neg):
        return a.operand
    if isinstance(a, BinOp) and a.op == "*" and isinstance(a.left, Const):
        return _mul(_const(-a.left.value), a.right)
    return Neg(a)


def _negative_term(b: Node) -> Node | None:
    """``-b`` if ``b`` carries an explicit minus sign (so ``a + b`` reads ``a - (-b)``)."""
    if isinstance(b, Neg):
        return b.operand
    if isinstance(b, Const) and b.value < 0:
        return _const(-b.value)
    if isinstance(b, BinOp) and b.op == "*" and isinstance(b.left, Const) and b.left.value < 0:
        return _mul(_const(-b.left.value), b.right)
    return None


def _add(a: Node, b: Node) -> Node:
    if isinstance(a, Const) and isinstance(b, Const):
        folded = _fold(lambda x, y: x + y, a.value, b.value)
        if folded is not None:
            return folded
    if _is(a, 0.0):
        return b
    if _is(b, 0.0):
        return a
    nb = _negative_term(b)
    if nb is not None:
        return _sub(a, nb)
    if isinstance(a, Neg):
        return _sub(b, a.operand)
    if a == b:
        return _mul(_const(2), a)
    return BinOp("+", a, b)


def _sub(a: Node, b: Node) -> Node:
    if isinstance(a, Const) and isinstance(b, Const):
        folded = _fold(lambda x, y: x - y, a.value, b.value)
        if folded is not None:
            return folded
    if _is(b, 0.0):
        return a
    if _is(a, 0.0):
        return _neg(b)
    if a == b:
        return ZERO
    nb = _negative_term(b)
    if nb is not None:
        return _add(a, nb)
    return BinOp("-", a, b)


def _mul(a: Node, b: Node) -> Node:
    if isinstance(a, Const) and isinstance(b, Const):
        folded = _fold(lambda x, y: x * y, a.value, b.value)
        if folded is not None:
            return folded
    if _is(a, 0.0) or _is(b, 0.0):
        return ZERO
    if _is(a, 1.0):
        return b
    if _is(b, 1.0):
        return a
    if isinstance(b, Const) and not isinstance(a, Const):
        a, b = b, a  # coefficients first
    if isinstance(a, Const):
        if a.value == -1.0:
            return _neg(b)
        if isinstance(b, Neg):
            return _mul(_const(-a.value), b.operand)
        if isinstance(b, BinOp) and b.op == "*" and isinstance(b.left, Const):
            folded = _fold(lambda x, y: x * y, a.value, b.left.value)
            if folded is not None:
                return _mul(folded, b.right)
        if isinstance(b, BinOp) and b.op == "/":
            return _div(_mul(a, b.left), b.right)
        return BinOp("*", a, b)
    if isinstance(a, Neg):
        return _neg(_mul(a.operand, b))
    if isinstance(b, Neg):
        return _neg(_mul(a, b.operand))
    # powers of one base: x x -> x**2, x**c x -> x**(c+1), x x**c -> x**(c+1)
    if a == b:
        return _pow(a, _const(2))
    if isinstance(a, BinOp) and a.op == "**" and isinstance(a.right, Const) and a.left == b:
        return _pow(b, _add(a.right, ONE))
    if isinstance(b, BinOp) and b.op == "**" and isinstance(b.right, Const) and b.left == a:
        return _pow(a, _add(b.right, ONE))
    # pull coefficients to the front: (c x) y -> c (x y), x (c y) -> c (x y)
    if isinstance(a, BinOp) and a.op == "*" and isinstance(a.left, Const):
        return _mul(a.left, _mul(a.right, b))
    if isinstance(b, BinOp) and b.op == "*" and isinstance(b.left, Const):
        return _mul(b.left, _mul(a, b.right))
    # (c / x) y -> (c y) / x
    if isinstance(a, BinOp) and a.op == "/" and isinstance(a.left, Const):
        return _div(_mul(a.left, b), a.right)
    if isinstance(b, BinOp) and b.op == "/" and isinstance(b.left, Const):
        return _div(_mul(b.left, a), b.right)
    return BinOp("*", a, b)


def _div(a: Node, b: Node) -> Node:
    if isinstance(a, Const) and isinstance(b, Const):
        folded = _fold(lambda x, y: x / y, a.value, b.value)
        if folded is not None:
            return folded
    if _is(b, 1.0):
        return a
    if _is(b, -1.0):
        return _neg(a)
    if _is(a, 0.0) and not _is(b, 0.0):
        return ZERO
    if a == b and not isinstance(a, Const):
        return ONE
    if isinstance(a, Neg):
        return _neg(_div(a.operand, b))
    return BinOp("/", a, b)


def _pow(a: Node, b: Node) -> Node:
    if isinstance(a, Const) and isinstance(b, Const):
        folded = _fold(math.pow, a.value, b.value)
        if folded is not None:
            return folded
    if _is(b, 0.0):
        return ONE
    if _is(b, 1.0):
        return a
    if _is(a, 1.0):
        return ONE
    if (
        isinstance(b, Const)
        and b.value.is_integer()
        and isinstance(a, BinOp)
        and a.op == "**"
        and isinstance(a.right, Const)
    ):
        # (x**c)**n -> x**(c n) for an integer n
        folded = _fold(lambda x, y: x * y, a.right.value, b.value)
        if folded is not None:
            return _pow(a.left, folded)
    return BinOp("**", a, b)


def _call(func: str, arg: Node) -> Node:
    if isinstance(arg, Const):
        folded = _fold(FUNCTIONS[func].scalar, arg.value)
        if folded is not None:
            return folded
    return Call(func, arg)


# ---- the functions -------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Function:
    array: Callable[[Any], Any]  # NumPy ufunc
    scalar: Callable[[float], float]  # for constant folding
    derivative: Callable[[Node], Node]  # d f(u) / du, as a tree in u
    sympy_name: str


def _sign_scalar(x: float) -> float:
    return float((x > 0) - (x < 0))


FUNCTIONS: dict[str, _Function] = {
    "sin": _Function(np.sin, math.sin, lambda u: _call("cos", u), "sin"),
    "cos": _Function(np.cos, math.cos, lambda u: _neg(_call("sin", u)), "cos"),
    "tan": _Function(
        np.tan, math.tan, lambda u: _add(ONE, _pow(_call("tan", u), _const(2))), "tan"
    ),
    "exp": _Function(np.exp, math.exp, lambda u: _call("exp", u), "exp"),
    "log": _Function(np.log, math.log, lambda u: _div(ONE, u), "log"),
    "sqrt": _Function(np.sqrt, math.sqrt, lambda u: _div(_const(0.5), _call("sqrt", u)), "sqrt"),
    "tanh": _Function(
        np.tanh, math.tanh, lambda u: _sub(ONE, _pow(_call("tanh", u), _const(2))), "tanh"
    ),
    "sinh": _Function(np.sinh, math.sinh, lambda u: _call("cosh", u), "sinh"),
    "cosh": _Function(np.cosh, math.cosh, lambda u: _call("sinh", u), "cosh"),
    "atan": _Function(
        np.arctan, math.atan, lambda u: _div(ONE, _add(ONE, _pow(u, _const(2)))), "atan"
    ),
    "abs": _Function(np.abs, abs, lambda u: _call("sign", u), "Abs"),
    "sign": _Function(np.sign, _sign_scalar, lambda u: ZERO, "sign"),
}
"""Allowed functions by canonical name (``arctan`` is accepted as an alias of ``atan``)."""

_ALIASES: dict[str, str] = {"arctan": "atan"}


def _allowed_text(variables: tuple[str, ...]) -> str:
    names = ", ".join(f"`{v}`" for v in variables)
    funcs = ", ".join(sorted([*FUNCTIONS, *_ALIASES]))
    return (
        f"allowed are numbers, the variable(s) {names}, the constants pi and e, "
        f"the operators + - * / ** and unary + -, parentheses, and one-argument calls of "
        f"{funcs}"
    )


# --------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------

_BINOPS: dict[type, str] = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.Pow: "**",
}
_BAD_BINOPS: dict[type, str] = {
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.MatMult: "@",
    ast.LShift: "<<",
    ast.RShift: ">>",
    ast.BitOr: "|",
    ast.BitAnd: "&",
    ast.BitXor: "^",
}
_NODE_KINDS: dict[type, str] = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscript",
    ast.Lambda: "lambda",
    ast.ListComp: "list comprehension",
    ast.SetComp: "set comprehension",
    ast.DictComp: "dict comprehension",
    ast.GeneratorExp: "generator expression",
    ast.Compare: "comparison",
    ast.BoolOp: "boolean operator",
    ast.IfExp: "conditional expression",
    ast.NamedExpr: "assignment expression",
    ast.List: "list",
    ast.Tuple: "tuple",
    ast.Set: "set",
    ast.Dict: "dict",
    ast.Starred: "starred expression",
    ast.JoinedStr: "f-string",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
    ast.Slice: "slice",
}


def _snippet(text: str, limit: int = 200) -> str:
    return text if len(text) <= limit else text[:limit] + "..."


class _Converter:
    """Checks a parsed :mod:`ast` tree against the allow-list and converts it."""

    def __init__(self, text: str, variables: tuple[str, ...]) -> None:
        self.text = text
        self.variables = variables

    def fail(self, what: str) -> ExpressionError:
        return ExpressionError(
            f"invalid expression {_snippet(self.text)!r}: {what}; {_allowed_text(self.variables)}"
        )

    def source(self, node: ast.AST) -> str:
        segment = ast.get_source_segment(self.text.strip(), node)
        if segment is None:  # pragma: no cover - parsed nodes carry positions
            segment = ast.unparse(node)
        return _snippet(segment, 60)

    def convert(self, node: ast.AST, depth: int = 0) -> Node:
        if depth > MAX_DEPTH:
            raise self.fail(f"it is nested more than {MAX_DEPTH} levels deep")
        d = depth + 1
        if isinstance(node, ast.Expression):
            return self.convert(node.body, d)
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.BinOp):
            op = _BINOPS.get(type(node.op))
            if op is None:
                sym = _BAD_BINOPS.get(type(node.op), type(node.op).__name__)
                hint = " (use ** for powers)" if sym == "^" else ""
                raise self.fail(f"operator `{sym}` is not allowed{hint}")
            left = self.convert(node.left, d)
            right = self.convert(node.right, d)
            return _BUILDERS[op](left, right)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return _neg(self.convert(node.operand, d))
            if isinstance(node.op, ast.UAdd):
                return self.convert(node.operand, d)
            sym = "not" if isinstance(node.op, ast.Not) else "~"
            raise self.fail(f"operator `{sym}` is not allowed")
        if isinstance(node, ast.Call):
            return self.call(node, d)
        kind = _NODE_KINDS.get(type(node), type(node).__name__)
        raise self.fail(f"{kind} `{self.source(node)}` is not allowed")

    def constant(self, node: ast.Constant) -> Node:
        value = node.value
        if type(value) in (int, float):
            try:
                v = float(value)
            except OverflowError:
                v = math.inf
            if not math.isfinite(v):
                raise self.fail(f"number `{self.source(node)}` is not finite")
            return _const(v)
        if isinstance(value, str | bytes):
            raise self.fail(f"string literal {value!r} is not allowed")
        raise self.fail(f"literal `{value!r}` is not allowed")

    def name(self, node: ast.Name) -> Node:
        ident = node.id
        if ident in self.variables:
            return Var(ident)
        if ident in CONSTANTS:
            return _const(CONSTANTS[ident], ident)
        if ident in FUNCTIONS or ident in _ALIASES:
            raise self.fail(f"`{ident}` is a function; call it as {ident}(...)")
        raise self.fail(f"name `{ident}` is not allowed")

    def call(self, node: ast.Call, depth: int) -> Node:
        if not isinstance(node.func, ast.Name):
            raise self.fail(
                f"call of `{self.source(node.func)}` is not allowed; only the listed "
                "functions may be called, by name"
            )
        fname = node.func.id
        canonical = _ALIASES.get(fname, fname)
        if canonical not in FUNCTIONS:
            if fname in self.variables:
                raise self.fail(f"variable `{fname}` is not a function")
            raise self.fail(f"function `{fname}` is not allowed")
        if node.keywords:
            kw = node.keywords[0].arg
            what = f"`{kw}=`" if kw is not None else "`**`"
            raise self.fail(f"keyword argument {what} in call of `{fname}` is not allowed")
        if len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise self.fail(f"function `{fname}` takes exactly one argument, got {len(node.args)}")
        return _call(canonical, self.convert(node.args[0], depth))


_BUILDERS: dict[str, Callable[[Node, Node], Node]] = {
    "+": _add,
    "-": _sub,
    "*": _mul,
    "/": _div,
    "**": _pow,
}


def _check_variables(variables: str | Iterable[str]) -> tuple[str, ...]:
    if isinstance(variables, str):
        variables = (variables,)
    try:
        names = tuple(variables)
    except TypeError:
        raise ExpressionError(
            f"`variables` must be a sequence of names, got {variables!r}"
        ) from None
    if not names:
        raise ExpressionError("`variables` must name at least one variable, got ()")
    for name in names:
        if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
            raise ExpressionError(f"`variables`: {name!r} is not a valid variable name")
        if name in CONSTANTS or name in FUNCTIONS or name in _ALIASES:
            raise ExpressionError(
                f"`variables`: {name!r} is the name of a constant or function of the language"
            )
    if len(set(names)) != len(names):
        raise ExpressionError(f"`variables` must be distinct, got {names!r}")
    return names


def parse_expression(text: str | float, variables: str | Iterable[str] = ("t",)) -> Expression:
    """Parse an expression from text, checking it against the allow-list.

    Parameters
    ----------
    text : str or float
        The expression, e.g. ``"0.2 + 0.3*cos(t)"``.  A plain number (``int`` or ``float``,
        not ``bool``) is accepted as a constant expression.  At most :data:`MAX_LENGTH`
        characters.
    variables : str or sequence of str
        Names of the free variables, by default only ``t`` (time, s).

    Returns
    -------
    Expression
        The parsed, simplified expression; its :attr:`Expression.text` is ``text``.

    Raises
    ------
    ExpressionError
        For syntax errors, anything outside the allow-list (see the module docstring),
        too long or too deeply nested text.  The message quotes the expression, names the
        offending element and lists what is allowed.
    """
    names = _check_variables(variables)
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        raise ExpressionError(
            f"an expression must be a string (or a number), got {type(text).__name__} "
            f"{_snippet(repr(text))}"
        )
    if not isinstance(text, str):
        if not math.isfinite(text):
            raise ExpressionError(f"a constant expression must be finite, got {text!r}")
        text = repr(text)
    conv = _Converter(text, names)
    if len(text) > MAX_LENGTH:
        raise conv.fail(f"it is {len(text)} characters long, more than {MAX_LENGTH}")
    if not text.strip():
        raise conv.fail("it is empty")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        where = f" at column {exc.offset}" if exc.offset else ""
        raise conv.fail(f"syntax error ({exc.msg}){where}") from None
    except (ValueError, RecursionError, MemoryError) as exc:
        raise conv.fail(f"it cannot be parsed ({type(exc).__name__})") from None
    root = conv.convert(tree)
    return Expression(root, names, text)


# --------------------------------------------------------------------------------------
# Printing, evaluation, differentiation
# --------------------------------------------------------------------------------------

_PREC_ADD, _PREC_MUL, _PREC_UNARY, _PREC_POW, _PREC_ATOM = 1, 2, 3, 4, 5
_OP_PREC = {"+": _PREC_ADD, "-": _PREC_ADD, "*": _PREC_MUL, "/": _PREC_MUL, "**": _PREC_POW}


def _format_number(v: float) -> str:
    if v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return repr(v)


def _to_str(node: Node) -> tuple[str, int]:
    """Text of ``node`` and its precedence level, parenthesised so that it parses back."""
    if isinstance(node, Const):
        if node.name is not None:
            return node.name, _PREC_ATOM
        s = _format_number(node.value)
        return s, (_PREC_UNARY if node.value < 0 else _PREC_ATOM)
    if isinstance(node, Var):
        return node.name, _PREC_ATOM
    if isinstance(node, Call):
        return f"{node.func}({_to_str(node.arg)[0]})", _PREC_ATOM
    if isinstance(node, Neg):
        s, p = _to_str(node.operand)
        if p <= _PREC_UNARY:
            s = f"({s})"
        return f"-{s}", _PREC_UNARY
    if isinstance(node, BinOp):
        prec = _OP_PREC[node.op]
        ls, lp = _to_str(node.left)
        rs, rp = _to_str(node.right)
        if node.op == "**":
            # ** is right-associative and binds tighter than a unary minus on its left.
            if lp <= _PREC_POW:
                ls = f"({ls})"
            if rp < _PREC_POW:
                rs = f"({rs})"
            return f"{ls}**{rs}", prec
        if lp < prec:
            ls = f"({ls})"
        if rp <= prec or rp == _PREC_UNARY:
            rs = f"({rs})"
        if node.op in "+-":
            return f"{ls} {node.op} {rs}", prec
        return f"{ls}{node.op}{rs}", prec
    raise TypeError(f"not an expression node: {node!r}")  # pragma: no cover


def _evaluate(node: Node, env: Mapping[str, np.ndarray]) -> np.ndarray | float:
    if isinstance(node, Const):
        return node.value
    if isinstance(node, Var):
        return env[node.name]
    if isinstance(node, Neg):
        return np.negative(_evaluate(node.operand, env))
    if isinstance(node, BinOp):
        a = _evaluate(node.left, env)
        b = _evaluate(node.right, env)
        if node.op == "+":
            return np.add(a, b)
        if node.op == "-":
            return np.subtract(a, b)
        if node.op == "*":
            return np.multiply(a, b)
        if node.op == "/":
            return np.divide(a, b)
        return np.power(a, b)
    if isinstance(node, Call):
        return FUNCTIONS[node.func].array(_evaluate(node.arg, env))
    raise TypeError(f"not an expression node: {node!r}")  # pragma: no cover


def _diff(node: Node, var: str) -> Node:
    if isinstance(node, Const):
        return ZERO
    if isinstance(node, Var):
        return ONE if node.name == var else ZERO
    if isinstance(node, Neg):
        return _neg(_diff(node.operand, var))
    if isinstance(node, Call):
        du = _diff(node.arg, var)
        if _is(du, 0.0):
            return ZERO
        return _mul(FUNCTIONS[node.func].derivative(node.arg), du)
    if isinstance(node, BinOp):
        a, b = node.left, node.right
        da, db = _diff(a, var), _diff(b, var)
        if node.op == "+":
            return _add(da, db)
        if node.op == "-":
            return _sub(da, db)
        if node.op == "*":
            return _add(_mul(da, b), _mul(a, db))
        if node.op == "/":
            if _is(db, 0.0):
                return _div(da, b)
            return _div(_sub(_mul(da, b), _mul(a, db)), _pow(b, _const(2)))
        # power
        if _is(db, 0.0):
            if _is(da, 0.0):
                return ZERO
            return _mul(_mul(b, _pow(a, _sub(b, ONE))), da)
        if _is(da, 0.0):
            return _mul(_mul(node, _call("log", a)), db)
        return _mul(node, _add(_mul(db, _call("log", a)), _div(_mul(b, da), a)))
    raise TypeError(f"not an expression node: {node!r}")  # pragma: no cover


def _has_var(node: Node) -> bool:
    if isinstance(node, Var):
        return True
    if isinstance(node, Const):
        return False
    if isinstance(node, Neg):
        return _has_var(node.operand)
    if isinstance(node, Call):
        return _has_var(node.arg)
    if isinstance(node, BinOp):
        return _has_var(node.left) or _has_var(node.right)
    return False  # pragma: no cover


def _free(node: Node, out: set[str]) -> None:
    if isinstance(node, Var):
        out.add(node.name)
    elif isinstance(node, Neg):
        _free(node.operand, out)
    elif isinstance(node, Call):
        _free(node.arg, out)
    elif isinstance(node, BinOp):
        _free(node.left, out)
        _free(node.right, out)


def _to_sympy(node: Node, symbols: Mapping[str, Any]) -> Any:
    import sympy as sp

    if isinstance(node, Const):
        if node.name == "pi":
            return sp.pi
        if node.name == "e":
            return sp.E
        if node.value.is_integer():
            return sp.Integer(int(node.value))
        return sp.Float(node.value)
    if isinstance(node, Var):
        return symbols[node.name]
    if isinstance(node, Neg):
        return -_to_sympy(node.operand, symbols)
    if isinstance(node, Call):
        return getattr(sp, FUNCTIONS[node.func].sympy_name)(_to_sympy(node.arg, symbols))
    if isinstance(node, BinOp):
        a = _to_sympy(node.left, symbols)
        b = _to_sympy(node.right, symbols)
        if node.op == "+":
            return sp.Add(a, b)
        if node.op == "-":
            return sp.Add(a, sp.Mul(-1, b))
        if node.op == "*":
            return sp.Mul(a, b)
        if node.op == "/":
            return sp.Mul(a, sp.Pow(b, -1))
        return sp.Pow(a, b)
    raise TypeError(f"not an expression node: {node!r}")  # pragma: no cover


@dataclass(frozen=True, slots=True)
class Expression:
    """An immutable, validated expression in a fixed set of variables.

    Create it with :func:`parse_expression`; the constructor itself does no validation.

    Attributes
    ----------
    root : Node
        The simplified expression tree.
    variables : tuple of str
        The names of the variables the expression may use, default ``("t",)``.
    text : str
        The text it was parsed from, or the canonical text for derived expressions.  It is
        kept for scenario files; equality ignores it and compares the trees.
    """

    root: Node
    variables: tuple[str, ...] = ("t",)
    text: str = field(default="", compare=False)

    def __str__(self) -> str:
        """Canonical text, which :func:`parse_expression` parses back to an equal tree."""
        return _to_str(self.root)[0]

    def __repr__(self) -> str:
        return f"Expression({str(self)!r}, variables={self.variables!r})"

    @property
    def is_constant(self) -> bool:
        """``True`` when the expression does not depend on any variable."""
        return not _has_var(self.root)

    @property
    def free_variables(self) -> frozenset[str]:
        """The variables that actually occur in the expression."""
        out: set[str] = set()
        _free(self.root, out)
        return frozenset(out)

    def evaluate(self, *args: np.ndarray | float, **kwargs: np.ndarray | float) -> np.ndarray:
        """Evaluate the expression, vectorised over NumPy arrays.

        Parameters
        ----------
        *args : array_like
            Values of the variables in the order of :attr:`variables`; for the default
            variables this is the time ``t`` (s), a float or an array of any shape.
        **kwargs : array_like
            Values of variables by name.

        Returns
        -------
        numpy.ndarray
            Float array of the broadcast shape of the given values (0-d for scalars);
            constants are broadcast to that shape.  Domain errors give ``nan`` / ``inf``
            with NumPy's usual warnings.

        Raises
        ------
        ExpressionError
            When a variable that occurs in the expression has no value, or a value is
            given for a name that is not a variable.
        """
        if len(args) > len(self.variables):
            raise ExpressionError(
                f"expression {str(self)!r} has {len(self.variables)} variable(s) "
                f"{self.variables!r}, got {len(args)} positional values"
            )
        env: dict[str, np.ndarray] = {}
        for name, value in zip(self.variables, args, strict=False):
            env[name] = np.asarray(value, dtype=float)
        for name, value in kwargs.items():
            if name not in self.variables:
                raise ExpressionError(
                    f"`{name}` is not a variable of expression {str(self)!r}; "
                    f"variables are {self.variables!r}"
                )
            if name in env:
                raise ExpressionError(f"variable `{name}` is given twice")
            env[name] = np.asarray(value, dtype=float)
        missing = sorted(self.free_variables - env.keys())
        if missing:
            raise ExpressionError(
                f"no value for variable(s) {', '.join(f'`{m}`' for m in missing)} "
                f"of expression {str(self)!r}"
            )
        shape = np.broadcast_shapes(*(v.shape for v in env.values())) if env else ()
        result = np.asarray(_evaluate(self.root, env), dtype=float)
        return np.array(np.broadcast_to(result, shape), dtype=float)

    __call__ = evaluate

    def derivative(self, var: str = "t") -> Expression:
        """Exact symbolic derivative with respect to ``var``.

        Parameters
        ----------
        var : str
            One of :attr:`variables`, default ``"t"``.

        Returns
        -------
        Expression
            The simplified derivative, in the same variables; its ``text`` is canonical.
            See the module notes on ``**``, ``abs`` and ``sign``.

        Raises
        ------
        ExpressionError
            If ``var`` is not one of the variables.
        """
        if var not in self.variables:
            raise ExpressionError(
                f"cannot differentiate with respect to `{var}`: the variables of "
                f"expression {str(self)!r} are {self.variables!r}"
            )
        root = _diff(self.root, var)
        return Expression(root, self.variables, _to_str(root)[0])

    def to_sympy(self, symbols: Mapping[str, Any] | None = None) -> Any:
        """The same expression as a SymPy object, built node by node.

        Parameters
        ----------
        symbols : mapping of str to sympy.Symbol, optional
            Symbols to use for the variables; real symbols of the same names by default.

        Returns
        -------
        sympy.Expr
        """
        import sympy as sp

        syms = dict(symbols or {})
        for name in self.variables:
            syms.setdefault(name, sp.Symbol(name, real=True))
        return _to_sympy(self.root, syms)
