"""Declared parameters and state: one declaration, read by validation, rows and docs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from armlab.control import available, controller_class, make_controller
from armlab.control.base import nominal_rows
from armlab.control.docs import parameters_markdown
from armlab.control.params import N_NOMINAL_ROWS, param
from armlab.errors import ParameterError

DOCS = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"


def test_docs_parameters_table_is_generated_from_the_declarations():
    assert DOCS.read_text() == parameters_markdown(), "run: python -m armlab.control.docs"


@pytest.mark.parametrize("name", available())
def test_rows_follow_the_declaration(name):
    cls = controller_class(name)
    c = make_controller(name)
    row = c.param_row()
    np.testing.assert_array_equal(row[:N_NOMINAL_ROWS], nominal_rows(c.nominal))
    assert row.size == cls.layout.n_param_rows
    for pname, spec in cls.params.items():
        first, n = cls.layout.params[pname]
        np.testing.assert_array_equal(row[first:first + n], spec.encode(getattr(c, pname)))
    assert len(c.state_names) == cls.layout.n_state_rows
    for spec in cls.params.values():  # every tunable parameter has a usable search range
        if spec.tune is not None:
            lo, hi = spec.tune
            assert lo < hi and (spec.scale == "linear" or lo > 0)


def test_validation_names_the_parameter_the_value_and_the_range():
    with pytest.raises(ParameterError, match=r"`phi` must be in \(0, inf\) \(rad/s\), got -0.1"):
        make_controller("smc", phi=-0.1)
    with pytest.raises(ParameterError, match=r"`K` must have 2 entries \(one per joint\)"):
        make_controller("smc", K=(1.0, 2.0, 3.0))
    with pytest.raises(ParameterError, match="`switch` must be one of sign, sat, tanh"):
        make_controller("smc", switch="sgn")
    with pytest.raises(ParameterError, match="did you mean `lam`"):
        make_controller("smc", lamda=4.0)
    assert make_controller("smc", K=30).K == (30.0, 30.0)  # a number for every joint
    assert make_controller("pid", tau_max=math.inf).tau_max == (math.inf, math.inf)


def test_a_search_range_must_be_usable():
    with pytest.raises(ValueError, match="low < high"):
        param(1.0, tune=(2.0, 1.0))
    with pytest.raises(ValueError, match="> 0 on a log scale"):
        param(1.0, tune=(0.0, 1.0), scale="log")
