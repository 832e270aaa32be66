"""Tests of the safe expression language :mod:`armlab.expr`."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import sympy as sp

from armlab.errors import ArmlabError, ExpressionError
from armlab.expr import MAX_DEPTH, MAX_LENGTH, Expression, parse_expression

T = np.linspace(0.3, 2.7, 25)  # positive, so that log / sqrt / t**t are defined
ts = sp.Symbol("t", real=True)

# (text, NumPy reference, independently built SymPy expression)
CASES = [
    (
        "0.2 + 0.3*cos(t)",
        lambda t: 0.2 + 0.3 * np.cos(t),
        sp.Float(0.2) + sp.Float(0.3) * sp.cos(ts),
    ),
    (
        "0.2 - 0.4*sin(t)",
        lambda t: 0.2 - 0.4 * np.sin(t),
        sp.Float(0.2) - sp.Float(0.4) * sp.sin(ts),
    ),
    (
        "0.2 + 0.3*(cos(t) + cos(2*t))",
        lambda t: 0.2 + 0.3 * (np.cos(t) + np.cos(2 * t)),
        sp.Float(0.2) + sp.Float(0.3) * (sp.cos(ts) + sp.cos(2 * ts)),
    ),
    ("8*sin(t)", lambda t: 8 * np.sin(t), 8 * sp.sin(ts)),
    ("-10*sin(2*t)", lambda t: -10 * np.sin(2 * t), -10 * sp.sin(2 * ts)),
    ("t**3*sin(2*t)", lambda t: t**3 * np.sin(2 * t), ts**3 * sp.sin(2 * ts)),
    ("exp(-t)*cos(3*t)", lambda t: np.exp(-t) * np.cos(3 * t), sp.exp(-ts) * sp.cos(3 * ts)),
    ("tan(t/3)", lambda t: np.tan(t / 3), sp.tan(ts / 3)),
    ("log(1 + t**2)", lambda t: np.log(1 + t**2), sp.log(1 + ts**2)),
    ("sqrt(1 + t**2)", lambda t: np.sqrt(1 + t**2), sp.sqrt(1 + ts**2)),
    ("tanh(2*t - 3)", lambda t: np.tanh(2 * t - 3), sp.tanh(2 * ts - 3)),
    ("sinh(t)/cosh(t)", lambda t: np.sinh(t) / np.cosh(t), sp.sinh(ts) / sp.cosh(ts)),
    ("atan(t**2)", lambda t: np.arctan(t**2), sp.atan(ts**2)),
    ("arctan(t)/t", lambda t: np.arctan(t) / t, sp.atan(ts) / ts),
    ("1/(1 + t)", lambda t: 1 / (1 + t), 1 / (1 + ts)),
    ("t**t", lambda t: t**t, ts**ts),
    ("2**t", lambda t: 2.0**t, 2**ts),
    ("e**(-t)", lambda t: np.e ** (-t), sp.E ** (-ts)),
    ("sin(t)**3", lambda t: np.sin(t) ** 3, sp.sin(ts) ** 3),
    ("t**-2 + t**0.5", lambda t: t**-2.0 + t**0.5, ts**-2 + ts ** sp.Float(0.5)),
    ("pi*t - -t", lambda t: np.pi * t + t, sp.pi * ts + ts),
    ("+t - (t - 1)/2", lambda t: t - (t - 1) / 2, ts - (ts - 1) / 2),
    ("abs(t - 1.5)", lambda t: np.abs(t - 1.5), sp.Abs(ts - sp.Float(1.5))),
    ("5", lambda t: np.full_like(t, 5.0), sp.Integer(5)),
]
IDS = [c[0] for c in CASES]


def _numeric(sym_expr):
    """A NumPy function of the SymPy expression (test-only use of lambdify)."""
    f = sp.lambdify(ts, sym_expr, "numpy")
    return lambda t: np.broadcast_to(np.asarray(f(t), dtype=float), np.shape(t))


def _away_from_kinks(text: str) -> np.ndarray:
    return T[np.abs(T - 1.5) > 0.05] if "abs" in text else T


@pytest.mark.parametrize(("text", "ref", "sym"), CASES, ids=IDS)
def test_evaluate_matches_numpy(text, ref, sym):
    e = parse_expression(text)
    np.testing.assert_allclose(e.evaluate(T), ref(T), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(e.evaluate(T), _numeric(sym)(T), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(("text", "ref", "sym"), CASES, ids=IDS)
def test_derivatives_match_finite_differences(text, ref, sym):
    e = parse_expression(text)
    t = _away_from_kinks(text)
    h = 1e-5
    d1 = e.derivative().evaluate(t)
    fd1 = (ref(t + h) - ref(t - h)) / (2 * h)
    np.testing.assert_allclose(d1, fd1, rtol=1e-7, atol=1e-7)
    h2 = 1e-4
    d2 = e.derivative().derivative().evaluate(t)
    fd2 = (ref(t + h2) - 2 * ref(t) + ref(t - h2)) / h2**2
    np.testing.assert_allclose(d2, fd2, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize(("text", "ref", "sym"), CASES, ids=IDS)
def test_derivatives_match_sympy(text, ref, sym):
    e = parse_expression(text)
    t = _away_from_kinks(text)
    for order in (1, 2, 3):
        e = e.derivative()
        # SymPy's distributional derivative of sign is a DiracDelta; away from the kink it is 0
        sym_d = sp.diff(sym, ts, order).replace(sp.DiracDelta, lambda *args: sp.S.Zero)
        expected = _numeric(sym_d)(t)
        np.testing.assert_allclose(e.evaluate(t), expected, rtol=1e-11, atol=1e-11)


@pytest.mark.parametrize(
    "text", ["t**3*sin(2*t)", "exp(-t)*cos(3*t)", "atan(t)/t", "sqrt(1 + t**2)", "t**t"]
)
def test_derivative_is_symbolically_exact(text):
    """With integer coefficients the derivative equals SymPy's exactly, not just numerically."""
    tp = sp.Symbol("t", positive=True)  # t**t needs t > 0
    e = parse_expression(text)
    sym = e.to_sympy({"t": tp})
    assert sp.simplify(e.derivative().to_sympy({"t": tp}) - sp.diff(sym, tp)) == 0
    assert sp.simplify(e.derivative().derivative().to_sympy({"t": tp}) - sp.diff(sym, tp, 2)) == 0


def test_derivatives_are_simplified():
    slow = parse_expression("0.2 + 0.3*cos(t)")
    assert str(slow.derivative()) == "-0.3*sin(t)"
    assert str(slow.derivative().derivative()) == "-0.3*cos(t)"
    assert str(parse_expression("8*sin(t)").derivative()) == "8*cos(t)"
    assert str(parse_expression("0.2 - 0.4*sin(t)").derivative().derivative()) == "0.4*sin(t)"
    assert str(parse_expression("t**3").derivative().derivative()) == "6*t"
    assert str(parse_expression("8").derivative()) == "0"
    assert str(parse_expression("t").derivative()) == "1"
    assert str(parse_expression("log(t)").derivative()) == "1/t"
    fast = parse_expression("0.2 + 0.3*(cos(t) + cos(2*t))")
    assert str(fast.derivative().derivative()) == "0.3*(-cos(t) - 4*cos(2*t))"
    # repeated derivatives of a product stay small
    assert len(str(parse_expression("t**3*sin(2*t)").derivative().derivative())) < 120


def test_abs_and_sign_derivatives():
    e = parse_expression("abs(t - 1)")
    assert str(e.derivative()) == "sign(t - 1)"
    assert e.derivative().derivative().is_constant
    np.testing.assert_array_equal(e.derivative().evaluate([0.0, 2.0]), [-1.0, 1.0])


@pytest.mark.parametrize(("text", "ref", "sym"), CASES, ids=IDS)
def test_str_round_trips(text, ref, sym):
    e = parse_expression(text)
    for x in (e, e.derivative(), e.derivative().derivative()):
        again = parse_expression(str(x))
        assert again == x, (str(x), str(again))
        np.testing.assert_array_equal(again.evaluate(T), x.evaluate(T))


@pytest.mark.parametrize(
    "text",
    [
        "-t**2",
        "(-t)**2",
        "(t**2)**0.5",
        "2**(-t)",
        "t**(-1)",
        "-(t*t)",
        "t - (t - 1)",
        "1/(t/2)",
        "-2*pi",
        "e**t",
        "-(sin(t) + 1)",
        "t/(-3)",
        "1e300*t",
        "1.5e-17*t",
        "(t - 1)*(t + 1)",
    ],
)
def test_str_round_trips_tricky_precedence(text):
    e = parse_expression(text)
    assert parse_expression(str(e)) == e
    np.testing.assert_allclose(e.evaluate(T), parse_expression(text).evaluate(T))


def test_text_keeps_source_and_str_is_canonical():
    e = parse_expression("0.2+0.3*cos( t )")
    assert e.text == "0.2+0.3*cos( t )"
    assert str(e) == "0.2 + 0.3*cos(t)"
    assert e == parse_expression("0.2 + 0.3*cos(t)")
    assert hash(e) == hash(parse_expression("0.2 + 0.3*cos(t)"))


def test_evaluate_shapes_and_broadcasting():
    e = parse_expression("0.2 + 0.3*cos(t)")
    assert e.evaluate(0.0).shape == ()
    assert float(e.evaluate(0.0)) == pytest.approx(0.5)
    assert e.evaluate(np.zeros((3, 4))).shape == (3, 4)
    c = parse_expression("8")
    assert c.is_constant
    out = c.evaluate(np.arange(5.0))
    assert out.shape == (5,) and out.dtype == float
    np.testing.assert_array_equal(out, 8.0)
    out[0] = 1.0  # a writable copy, not a read-only broadcast view
    assert c(np.zeros((2, 2))).shape == (2, 2)
    assert parse_expression("pi").is_constant
    assert not parse_expression("0*t + t").is_constant
    assert parse_expression("0*t").is_constant  # simplified away


def test_numbers_are_accepted_as_constant_expressions():
    assert parse_expression(8).is_constant
    assert float(parse_expression(-0.25).evaluate(1.0)) == -0.25
    with pytest.raises(ExpressionError, match="got bool"):
        parse_expression(True)
    with pytest.raises(ExpressionError, match="must be finite"):
        parse_expression(float("nan"))
    with pytest.raises(ExpressionError, match="must be a string"):
        parse_expression(["t"])


def test_several_variables():
    e = parse_expression("q*sin(t) + q**2", variables=("t", "q"))
    assert e.variables == ("t", "q")
    assert e.free_variables == {"t", "q"}
    np.testing.assert_allclose(e.evaluate(1.0, 2.0), 2 * np.sin(1.0) + 4)
    np.testing.assert_allclose(e.evaluate(t=[0.0, 1.0], q=2.0), [4.0, 2 * np.sin(1.0) + 4])
    assert str(e.derivative("q")) == "sin(t) + 2*q"
    assert str(e.derivative("t")) == "q*cos(t)"
    with pytest.raises(ExpressionError, match="no value for variable.*`q`"):
        e.evaluate(1.0)
    with pytest.raises(ExpressionError, match="`x` is not a variable"):
        e.evaluate(1.0, x=2.0)
    with pytest.raises(ExpressionError, match="given twice"):
        e.evaluate(1.0, t=2.0)
    with pytest.raises(ExpressionError, match="3 positional values"):
        e.evaluate(1.0, 2.0, 3.0)
    with pytest.raises(ExpressionError, match="differentiate with respect to `x`"):
        e.derivative("x")
    # a single variable may be named as a string
    assert parse_expression("s + 1", variables="s").variables == ("s",)


@pytest.mark.parametrize(
    ("variables", "fragment"),
    [
        ((), "at least one"),
        (("t", "t"), "distinct"),
        (("sin",), "constant or function"),
        (("pi",), "constant or function"),
        (("1x",), "not a valid variable name"),
        (("lambda",), "not a valid variable name"),
        (3, "sequence of names"),
    ],
)
def test_bad_variables(variables, fragment):
    with pytest.raises(ExpressionError, match=fragment):
        parse_expression("1", variables=variables)


BAD = [
    ("__import__('os')", "function `__import__` is not allowed"),
    ("__import__('os').system('ls')", "call of `__import__('os').system` is not allowed"),
    ("t.real", "attribute access `t.real` is not allowed"),
    ("x+1", "name `x` is not allowed"),
    ("sin(t", "syntax error"),
    ("t +", "syntax error"),
    ("lambda: 1", "lambda `lambda: 1` is not allowed"),
    ("'a'", "string literal 'a' is not allowed"),
    ("b'a'", "string literal b'a' is not allowed"),
    ("t[0]", "subscript `t[0]` is not allowed"),
    ("open('f')", "function `open` is not allowed"),
    ("eval('1')", "function `eval` is not allowed"),
    ("t^2", "operator `^` is not allowed (use ** for powers)"),
    ("t // 2", "operator `//` is not allowed"),
    ("t % 2", "operator `%` is not allowed"),
    ("~t", "operator `~` is not allowed"),
    ("not t", "operator `not` is not allowed"),
    ("sin", "`sin` is a function; call it as sin(...)"),
    ("t(1)", "variable `t` is not a function"),
    ("sin(t, 2)", "function `sin` takes exactly one argument, got 2"),
    ("cos()", "function `cos` takes exactly one argument, got 0"),
    ("sin(*t)", "takes exactly one argument"),
    ("sin(x=t)", "keyword argument `x=` in call of `sin` is not allowed"),
    ("1 if t else 2", "conditional expression `1 if t else 2` is not allowed"),
    ("[t for t in (1, 2)]", "list comprehension"),
    ("(t for t in (1, 2))", "generator expression"),
    ("{t: 1}", "dict `{t: 1}` is not allowed"),
    ("(t, 1)", "tuple `(t, 1)` is not allowed"),
    ("t < 1", "comparison `t < 1` is not allowed"),
    ("t and 1", "boolean operator `t and 1` is not allowed"),
    ("(y := 1)", "assignment expression `y := 1` is not allowed"),
    ("f'{t}'", "f-string"),
    ("True", "literal `True` is not allowed"),
    ("None", "literal `None` is not allowed"),
    ("1j", "literal `1j` is not allowed"),
    ("1e999", "number `1e999` is not finite"),
    ("import os", "syntax error"),
    ("t = 1", "syntax error"),
    ("t; 1", "syntax error"),
    ("", "it is empty"),
    ("   ", "it is empty"),
    ("\x00", "null bytes"),
    ("t" + "+t" * 600, f"more than {MAX_LENGTH}"),
    ("-" * 200 + "t", f"nested more than {MAX_DEPTH} levels deep"),
    ("+".join(["t"] * 150), f"nested more than {MAX_DEPTH} levels deep"),
    ("sin(" * 120 + "t" + ")" * 120, f"nested more than {MAX_DEPTH} levels deep"),
]


@pytest.mark.parametrize(("text", "fragment"), BAD, ids=[b[0][:30] for b in BAD])
def test_bad_input_is_rejected_with_a_clear_message(text, fragment):
    with pytest.raises(ExpressionError) as info:
        parse_expression(text)
    msg = str(info.value)
    assert fragment in msg
    # the message quotes the expression (a prefix of long ones) and lists what is allowed
    quoted = text if len(text) <= 200 else text[:200]
    assert quoted in msg or repr(quoted)[1:-1] in msg
    assert "allowed are numbers, the variable(s) `t`" in msg
    assert "sin" in msg and "**" in msg and "pi" in msg
    assert isinstance(info.value, ArmlabError) and isinstance(info.value, ValueError)


def test_message_lists_the_given_variables():
    with pytest.raises(ExpressionError, match=r"name `t` is not allowed.*`s`, `u`"):
        parse_expression("t + s", variables=("s", "u"))


def test_no_eval_side_effects(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for text in ("open('f', 'w')", "__import__('os').remove('x')", "exec('1')"):
        with pytest.raises(ExpressionError):
            parse_expression(text)
    assert list(tmp_path.iterdir()) == []


def test_domain_errors_give_nan_not_exceptions():
    e = parse_expression("log(t) + sqrt(t)")
    with np.errstate(invalid="ignore", divide="ignore"):
        out = e.evaluate([-1.0, 0.0, 1.0])
    assert np.isnan(out[0]) and np.isneginf(out[1]) and out[2] == 1.0


def test_constant_folding_keeps_invalid_constant_operations_symbolic():
    # log(0) cannot be folded to a finite number; the node stays and evaluates to -inf
    e = parse_expression("log(0) + t")
    assert "log(0)" in str(e)
    with np.errstate(divide="ignore"):
        assert np.isneginf(e.evaluate(1.0))
    assert str(parse_expression("2*3 + cos(0)")) == "7"


def test_expressions_are_immutable_hashable_and_picklable():
    e = parse_expression("0.2 + 0.3*cos(t)")
    with pytest.raises(AttributeError):
        e.root = None  # type: ignore[misc]
    assert pickle.loads(pickle.dumps(e)) == e
    assert pickle.loads(pickle.dumps(e)).text == e.text
    assert len({e, parse_expression("0.2 + 0.3*cos(t)")}) == 1
    assert isinstance(e.derivative(), Expression)
    assert repr(e) == "Expression('0.2 + 0.3*cos(t)', variables=('t',))"


def test_to_sympy_uses_named_constants():
    e = parse_expression("pi*t + e")
    assert e.to_sympy({"t": ts}) == sp.pi * ts + sp.E
