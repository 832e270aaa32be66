"""The tune study schema and search space: errors name the key, the value and what is allowed."""

from __future__ import annotations

import tomllib

import pytest

from armlab.errors import ScenarioError
from armlab.tune.space import search_space
from armlab.tune.study import load_tune_study, parse_tune_study
from tests.tune.conftest import write_study


def _data(tmp_path, **kw):
    return tomllib.loads(write_study(tmp_path, **kw).read_text())


def test_search_space_from_the_declaration(tmp_path):
    study, _ = load_tune_study(write_study(tmp_path))
    space = search_space(study)
    names = [d.name for d in space.dimensions]
    assert names == ["K[0]", "K[1]", "lam[0]", "lam[1]", "phi"]
    k0 = space.dimensions[0]
    from armlab.control import controller_class

    spec = controller_class("smc").params["K"]
    assert (k0.low, k0.high, k0.log) == (*spec.tune, spec.scale == "log")
    p = space.controller_params({"K[0]": 3.0, "K[1]": 4.0, "lam[0]": 5.0, "lam[1]": 6.0,
                                 "phi": 0.2})  # fmt: skip
    assert p == {"switch": "sat", "K": (3.0, 4.0), "lam": (5.0, 6.0), "phi": 0.2}


def test_choice_parameter_is_categorical(tmp_path):
    data = _data(tmp_path)
    del data["fixed"]
    data["params"]["switch"] = {"choices": ["sat", "tanh"]}
    space = search_space(parse_tune_study(data))
    d = space.dimensions[-1]
    assert d.name == "switch" and d.choices == ("sat", "tanh")


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d.update(batchh=3), "`batchh`: unknown key"),
        (lambda d: d.update(objectives=[{"terms": {"iae": 1.0}}]), "exactly one of"),
        (lambda d: d["objective"].update(terms={"rms_eror": 1.0}), "did you mean 'rms_error'"),
        (lambda d: d.update(sampler="cmaes"), "'cmaes' does not handle constraints"),
        (lambda d: d["constraints"][1].update(group="hodl"), "group 'hodl' is not an ensemble"),
        (lambda d: d["objective"].update(alpha=1.5), "`objective.alpha`"),
    ],
)
def test_schema_errors(tmp_path, change, match):
    data = _data(tmp_path)
    change(data)
    with pytest.raises(ScenarioError, match=match):
        parse_tune_study(data, "'t.toml'")


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"Kk": {}}, r"`params.Kk`: `smc` has no parameter 'Kk' \(did you mean 'K'\?\)"),
        ({"K": {"low": -1.0, "high": 5.0, "scale": "linear"}},
         r"search bound -1 is outside the allowed range \(0, inf\)"),
        ({"K": {"choices": ["a"]}}, "`choices` is for choice parameters only"),
    ],
)
def test_search_space_errors(tmp_path, params, match):
    data = _data(tmp_path)
    data["params"] = params
    with pytest.raises(ScenarioError, match=match):
        search_space(parse_tune_study(data))


def test_the_shipped_example_is_a_valid_study():
    from armlab.tune import example_path, prepare

    prep = prepare(example_path())
    assert len(prep.space.dimensions) == 6
    assert len(prep.ensemble) == 64
    # common random numbers: a trial changes the controllers only
    runs, _ = prep.ensemble.trial_runs([prep.space.controller_params(
        {d.name: d.low for d in prep.space.dimensions})])  # fmt: skip
    base = prep.ensemble.runs
    assert all(a.plant is b.plant and a.seed == b.seed and a.disturbance is b.disturbance
               for a, b in zip(runs, base, strict=True))  # fmt: skip
    assert runs[0].controller.K == (1.0, 1.0)
