"""``armlab`` as a Unix tool: listings a script can read, and no side effect before the checks."""

from __future__ import annotations

import io
import json

import pytest
from typer.testing import CliRunner

from armlab.cli import app
from armlab.cli.checks import did_you_mean
from armlab.cli.listing import emit
from armlab.control import available, controller_class
from armlab.metrics import METRIC_UNITS
from armlab.scenarios import builtin_names

runner = CliRunner()

#: Box-drawing characters (U+2500-U+257F), which a plain listing must not contain.
BOX = {chr(c) for c in range(0x2500, 0x2580)}


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


def rows(text: str) -> list[list[str]]:
    return [line.split("\t") for line in text.splitlines()]


def one_error(res) -> str:
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "Traceback" not in res.output
    return lines[0]


# --------------------------------------------------------------------------- listings


@pytest.mark.parametrize("command", ["scenarios", "controllers", "metrics"])
def test_piped_listing_is_plain_tab_separated(command):
    res = invoke(command)
    assert res.exit_code == 0, res.output
    assert not BOX & set(res.stdout)
    table = rows(res.stdout)
    assert table and len({len(r) for r in table}) == 1  # one record per line, same fields


def test_controllers_lists_the_registry():
    table = rows(invoke("controllers").stdout)
    assert [r[0] for r in table] == available()
    assert [r[1] for r in table] == [controller_class(n).__name__ for n in available()]
    assert all(r[2] for r in table)


def test_metrics_lists_every_metric_with_its_unit():
    table = rows(invoke("metrics").stdout)
    assert {r[0]: r[1] for r in table} == METRIC_UNITS
    assert all(r[2] for r in table)  # every metric is described


@pytest.mark.parametrize(
    ("command", "names"),
    [("scenarios", builtin_names), ("controllers", available),
     ("metrics", lambda: list(METRIC_UNITS))],
)  # fmt: skip
def test_listing_as_json(command, names):
    res = invoke(command, "--json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [d["name"] for d in doc] == names()
    assert all(set(d) == set(doc[0]) for d in doc)


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_a_table_and_a_pipe_plain_lines(monkeypatch):
    records = [{"name": "a", "unit": "rad"}, {"name": "b\tc", "unit": "N m"}]
    tty = _Terminal()
    monkeypatch.setattr("sys.stdout", tty)
    emit(records, ["name", "unit"], title="t")
    assert BOX & set(tty.getvalue()) and "N m" in tty.getvalue()
    pipe = io.StringIO()
    monkeypatch.setattr("sys.stdout", pipe)
    emit(records, ["name", "unit"])
    assert pipe.getvalue() == "a\trad\nb c\tN m\n"  # a tab inside a field cannot split it


# --------------------------------------------------------------------------- did you mean


def test_did_you_mean_offers_only_close_names():
    assert did_you_mean("smx", ["smc", "pid", "tdc"]) == "did you mean `smc`?"
    assert did_you_mean("zzzz", ["smc", "pid"]) == ""


@pytest.mark.parametrize(
    ("args", "hint"),
    [(["simulate", "thesis_fst", "--out", "o"], "`thesis_fast`"),
     (["show", "hold_fxed"], "`hold_fixed`"),
     (["animate", "thesis_parametrc", "--out", "a.gif"], "`thesis_parametric`"),
     (["compare", "--controllers", "smc,smx", "--out", "o"], "`smc`"),
     (["compare", "--controllers", "smc", "--scenarios", "p2p_mve", "--out", "o"], "`p2p_move`")],
)  # fmt: skip
def test_misspelt_names_get_a_suggestion_and_nothing_is_written(tmp_path, monkeypatch, args,
                                                                hint):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    err = one_error(invoke(*args))
    assert f"did you mean {hint}" in err
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- checks first


@pytest.fixture
def no_runs(monkeypatch):
    """Make every simulation (and the reproduction) fail loudly if a command reaches it."""
    import armlab.compare
    import armlab.report.reproduce
    from armlab.scenarios import Scenario

    def boom(*a, **k):
        raise AssertionError("simulated before the inputs were checked")

    monkeypatch.setattr(Scenario, "simulate", boom)
    monkeypatch.setattr(armlab.compare, "run_comparison", boom)
    monkeypatch.setattr(armlab.report.reproduce, "reproduce", boom)


@pytest.mark.parametrize(
    ("args", "words"),
    [(["simulate", "thesis_fast", "--out", "a_file"], ["--out a_file", "not a folder"]),
     (["simulate", "thesis_fast", "--out", "a_file/run"], ["a_file is a file"]),
     (["compare", "--controllers", "smc", "--out", "a_file"], ["--out a_file", "not a folder"]),
     (["compare", "--controllers", "smc,foo", "--out", "new"], ["unknown controller `foo`"]),
     (["reproduce", "--out", "a_file"], ["--out a_file", "not a folder"]),
     (["animate", "thesis_fast", "--out", "arm.png"], ["--out arm.png", ".gif"]),
     (["animate", "thesis_fast", "--out", "a_file/arm.gif"], ["a_file is a file"]),
     (["animate", "thesis_fast", "--out", "new/arm.gif", "--fps", "0"], ["`fps`", "0"]),
     (["animate", "thesis_fast", "--out", "new/arm.gif", "--size", "50"], ["`size`", "50"])],
)  # fmt: skip
def test_bad_input_is_found_before_any_run_or_folder(tmp_path, monkeypatch, no_runs, args,
                                                     words):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("keep me")
    err = one_error(invoke(*args))
    for w in words:
        assert w in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    assert (tmp_path / "a_file").read_text() == "keep me"


def test_compare_refuses_two_scenarios_of_one_name(tmp_path, monkeypatch, no_runs):
    # edited copies of one built-in keep its `name`: compare would merge their rows and ranks
    monkeypatch.chdir(tmp_path)
    toml = invoke("show", "thesis_dist2").stdout
    (tmp_path / "a.toml").write_text(toml)
    (tmp_path / "b.toml").write_text(toml.replace("t_final = 20.0", "t_final = 12.0"))
    err = one_error(invoke("compare", "--controllers", "smc", "--scenarios", "a.toml,b.toml",
                           "--out", "new"))  # fmt: skip
    assert "`thesis_dist2`" in err and "a.toml" in err and "b.toml" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.toml", "b.toml"]
