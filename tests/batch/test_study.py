"""The study file: schema, run order, random draws, errors raised before any run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from armlab.batch import example_path, load_study, make_plan, run_sweep
from armlab.errors import ScenarioError
from tests.batch.conftest import SMALL, write_study


def test_example_study_parses_and_plans():
    st, text = load_study(example_path())
    assert st.n_runs == 6 * 6 * 8
    assert st.grid_shape == (6, 6)
    plan = make_plan(st, text, example_path())
    assert plan.fast  # the fast builder agrees with the scenario path on this study
    assert plan.steps_per_run == 100_000


def test_run_order_grid_then_samples(small_study):
    st, _ = load_study(small_study)
    assert st.n_runs == 12 and st.n_chunks == 3
    assert st.chunk_bounds(2) == (10, 12)
    got = [(st.realise(i)[0]["plant.m1"], st.realise(i)[0]["amplitude"]) for i in range(12)]
    # first axis slowest, then the second axis, then the n_samples replicates
    want = [(m, a) for m in (0.5, 0.7, 1.2) for a in (2.0, 12.0) for _ in range(2)]
    assert got == want


def test_random_draws_come_from_root_seed_entry_and_block(small_study):
    """Entry k of run i: item i % DRAW_BLOCK of one draw from default_rng([root, k, block])."""
    from armlab.batch.study import DRAW_BLOCK

    st, _ = load_study(small_study)
    for index in (0, 5, 11):
        values, overrides = st.realise(index)
        b, j = divmod(index, DRAW_BLOCK)
        seeds = np.random.default_rng([7, 0, b]).integers(0, 2**32, size=DRAW_BLOCK)
        k = np.random.default_rng([7, 1, b]).uniform([20.0, 15.0], [28.0, 23.0], (DRAW_BLOCK, 2))
        assert values["seed"] == int(seeds[j]) == overrides["seed"]
        assert values["controller.K"] == list(k[j])
        # scaled paths: low = -A, high = +A
        a = values["amplitude"]
        assert overrides["disturbance.d1.low"] == -a and overrides["disturbance.d1.high"] == a
    # pure function of the index: asking twice, or in another order, gives the same
    assert st.realise(5) == st.realise(5)


def test_distributions_and_linspace_range(tmp_path):
    path = write_study(
        tmp_path,
        """
        base = "thesis_slow_sat"
        n_samples = 50
        [[grid]]
        path = "initial.q"
        values = [[0.0, 0.0], [0.1, -0.1]]
        [[grid]]
        path = "seed"
        range = [3, 9, 3]
        [[grid]]
        path = "plant.m2"
        linspace = [0.4, 0.6, 3]
        [[random]]
        path = "plant.payload"
        distribution = "log-uniform"
        low = 0.01
        high = 1.0
        [[random]]
        path = "nominal.m1"
        distribution = "normal"
        mean = 0.7
        std = 0.05
    """,
    )
    st, _ = load_study(path)
    assert st.grid_shape == (2, 2, 3)
    assert st.grid[1].axis_values() == [3, 6]
    assert st.grid[2].axis_values() == pytest.approx([0.4, 0.5, 0.6])
    pay = np.array([st.realise(i)[0]["plant.payload"] for i in range(st.n_runs)])
    assert pay.min() >= 0.01 and pay.max() <= 1.0
    assert np.median(np.log(pay)) == pytest.approx(np.log(0.1), abs=0.3)


BAD = [
    # (snippet replacing / added to the small study, expected words in the message)
    ("colour = 'red'\n", ["`colour`", "unknown key"]),
    (
        "[[grid]]\npath = 'plant.m2'\nvalues = [0.5]\nlinspace = [0, 1, 3]\n",
        ["grid[2]", "exactly one of"],
    ),
    ("[[grid]]\npath = 'plant.m2'\nlinspace = [0, 1]\n", ["grid[2]", "linspace"]),
    ("[[grid]]\npath = 'plant.m2'\nvalue = [0.5]\n", ["grid[2].value", "unknown key"]),
    (
        "[[random]]\npath = 'plant.m2'\ndistribution = 'normal'\nmean = 0.5\n",
        ["random[2]", "needs `std`"],
    ),
    (
        "[[random]]\npath = 'plant.m2'\ndistribution = 'log-uniform'\nlow = 0.0\nhigh = 1.0\n",
        ["random[2]", "low` > 0"],
    ),
    ("[[random]]\npath = 'plant.m2'\ndistribution = 'gamma'\n", ["random[2].distribution"]),
    ("[[grid]]\npath = 'plant.m1'\nvalues = [1.0]\n", ["grid[2]", "`grid[0]` varies"]),
    ("[[grid]]\npath = ['plant.m2', 'plant.l2']\nvalues = [1.0]\n", ["grid[2]", "needs a `name`"]),
    ("[[grid]]\npath = 'plant.m2'\nname = 'status'\nvalues = [1.0]\n", ["result column"]),
]


@pytest.mark.parametrize("snippet, words", BAD)
def test_schema_errors_name_the_key(tmp_path, snippet, words):
    text = SMALL.replace("[overrides]", snippet + "\n[overrides]", 1)
    if snippet.startswith("[["):  # array-of-tables entries go after the existing ones
        text = SMALL.replace("[success]", snippet + "\n[success]", 1)
    if snippet.startswith("colour"):
        text = snippet + SMALL
    path = write_study(tmp_path, text)
    with pytest.raises(ScenarioError) as e:
        load_study(path)
    for w in words:
        assert w in str(e.value), str(e.value)


@pytest.mark.parametrize(
    "change, words",
    [
        # a key path the base scenario does not have
        (('path = "plant.m1"', 'path = "plant.mass1"'), ["grid[0]", "plant.mass1"]),
        # a value the scenario rejects (a mass must be > 0), for one grid value only
        (("values = [0.5, 0.7, 1.2]", "values = [0.5, -0.7, 1.2]"), ["grid[0]", "plant.m1"]),
        # a value of the wrong type
        (("values = [0.5, 0.7, 1.2]", 'values = [0.5, "heavy", 1.2]'), ["plant.m1", "number"]),
        # a controller parameter that does not exist
        (('path = "controller.K"', 'path = "controller.gain"'), ["controller.gain"]),
        # a fixed override that is invalid
        (('"sim.t_final" = 0.5', '"sim.t_final" = -1.0'), ["overrides", "sim.t_final"]),
        # an unknown base scenario
        (('base = "thesis_dist3"', 'base = "thesis_dist9"'), ["`base`", "thesis_dist9"]),
        (('base = "thesis_dist3"', 'base = "missing.toml"'), ["`base`", "missing.toml"]),
        # a map axis that is not an input column (a typo), or not a number per run
        (('map = ["plant.m1", "amplitude"]', 'map = ["plant.m1", "amplitud"]'),
         ["summary.map[1]", "'amplitud'", "did you mean 'amplitude'"]),
        (('map = ["plant.m1", "amplitude"]', 'map = ["controller.K", "amplitude"]'),
         ["summary.map[0]", "'controller.K'", "vector", "allowed: 'plant.m1', 'amplitude'"]),
    ],
)  # fmt: skip
def test_errors_against_the_base_scenario_before_any_run(tmp_path, change, words):
    old, new = change
    assert old in SMALL
    path = write_study(tmp_path, SMALL.replace(old, new, 1))
    out = tmp_path / "out"
    with pytest.raises(ScenarioError) as e:
        run_sweep(path, out, progress=False)
    msg = str(e.value)
    for w in words:
        assert w in msg, msg
    assert not (out / "chunks").exists() and not (out / "manifest.json").exists()


def test_file_errors(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read study file"):
        load_study(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("base = \n", encoding="utf-8")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_study(bad)
    nobase = write_study(tmp_path, "root_seed = 1\n", "nobase.toml")
    with pytest.raises(ScenarioError, match="`base`: required key is missing"):
        load_study(nobase)


def test_replicates_need_something_random(tmp_path):
    path = write_study(tmp_path, 'base = "thesis_dist3"\nn_samples = 3\n')
    with pytest.raises(ScenarioError, match="nothing is random"):
        load_study(path)


def test_base_path_relative_to_the_study(tmp_path):
    from armlab.scenarios import load_scenario

    sub = tmp_path / "cases"
    sub.mkdir()
    (sub / "mine.toml").write_text(load_scenario("thesis_dist1").to_toml(), encoding="utf-8")
    path = write_study(
        sub,
        'base = "mine.toml"\n[overrides]\n"disturbance.d1" = '
        '{ kind = "sine", amplitude = 8.0 }\n[[grid]]\n'
        'path = "disturbance.d1.amplitude"\nvalues = [4.0, 8.0]\n',
    )
    st, text = load_study(path)
    plan = make_plan(st, text, path)
    assert plan.base.disturbance.d1["kind"] == "sine"
    assert plan.scenario(1).disturbance.d1["amplitude"] == 8.0
    assert Path(plan.study_path) == path


def test_table_values_and_indexed_paths(tmp_path):
    """Whole disturbance tables as grid values (JSON column) and `initial.q[0]` paths."""
    from armlab.batch.sweep import _build, _simulate, _table

    path = write_study(
        tmp_path,
        """
        base = "thesis_dist1"
        [overrides]
        "sim.t_final" = 0.2
        "sim.transient" = 0.1
        [[grid]]
        path = "disturbance.d1"
        values = [{ kind = "sine", amplitude = 8.0 }, "4*sin(2*t)", 3.0]
        [[grid]]
        path = "initial.q[0]"
        values = [0.0, 0.1]
    """,
    )
    st, text = load_study(path)
    plan = make_plan(st, text, path)
    assert plan.scenario(0).disturbance.d1 == {"kind": "sine", "amplitude": 8.0}
    assert plan.scenario(3).initial.q == [0.1, 0.0]
    assert plan.fast  # whole tables and indexed paths build by columns too
    built = _build(plan, 0, st.n_runs)
    assert all(e == "" for e in built.errors)
    table = _table(plan, 0, st.n_runs, built, _simulate(plan, built.runs, built.configs, 1))
    col = table.column("disturbance.d1").to_pylist()
    assert [json.loads(x) for x in col[::2]] == [
        {"kind": "sine", "amplitude": 8.0},
        "4*sin(2*t)",
        3.0,
    ]
    assert table.column("initial.q[0]").to_pylist() == [0.0, 0.1] * 3
    assert set(table.column("status").to_pylist()) == {"finished"}


def test_chunk_inputs_equal_the_runs_alone(tmp_path):
    """Inputs of any range of runs (across draw blocks) equal each run's realise()."""
    from armlab.batch.study import DRAW_BLOCK

    path = write_study(
        tmp_path,
        """
        base = "thesis_slow_sat"
        n_samples = 1500
        [[grid]]
        path = "plant.m1"
        values = [0.5, 0.9]
        [[random]]
        path = "controller.K"
        distribution = "normal"
        mean = [24.0, 19.0]
        std = [1.0, 1.0]
        [[random]]
        path = "seed"
        distribution = "integers"
        high = 1000
    """,
    )
    st, _ = load_study(path)
    assert st.n_runs == 3000 > 2 * DRAW_BLOCK
    for start, stop in [(0, 3000), (1000, 1050), (1023, 1025), (2990, 3000), (7, 7)]:
        inp = st.inputs(start, stop)
        k_draws, seeds = inp.draws
        m1 = inp.entry_array(0)
        for i, index in enumerate(range(start, stop)):
            if index % 97 and stop - start > 100:
                continue  # a sample of the long ranges
            values, _ = st.realise(index)
            assert values["plant.m1"] == m1[i]
            assert values["controller.K"] == list(k_draws[i])
            assert values["seed"] == seeds[i]
    # the draws of distinct runs differ (no block repeats another)
    k = st.inputs(0, 3000).draws[0]
    assert np.unique(k[:, 0]).size == 3000
