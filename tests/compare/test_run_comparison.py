"""``run_comparison``: files, columns, ranks, the fairness statement; short scenarios."""

import pandas as pd
import pytest

from armlab.compare import COLUMNS, THESIS_SET, _expand, run_comparison
from armlab.control import available
from armlab.errors import ParameterError
from armlab.scenarios import load_scenario


def _short(name, t_final=4.0):
    return load_scenario(name).with_overrides({"sim.t_final": t_final, "sim.transient": 2.0})


def test_expand_names():
    assert _expand("all", "all", available()) == available()
    assert _expand("thesis", "thesis", THESIS_SET) == list(THESIS_SET)
    assert _expand(" smc, pid ,smc", "all", available()) == ["smc", "pid"]
    assert len(THESIS_SET) == 11
    with pytest.raises(ParameterError):
        _expand(" , ", "all", available())


def test_comparison_writes_csv_markdown_and_plots(tmp_path, capsys):
    scs = [_short("thesis_dist2"), _short("hold_fixed")]
    md = run_comparison(["smc", "pid_smc", "smc_pe"], scs, tmp_path, progress=True)
    assert "[6/6] hold_fixed / smc_pe: finished" in capsys.readouterr().err
    assert md == tmp_path / "comparison.md"
    df = pd.read_csv(tmp_path / "comparison.csv")
    assert len(df) == 6 and set(df["status"]) == {"finished"}
    for c in COLUMNS:
        assert f"{c}_1" in df and f"{c}_2" in df
    d2 = df[df["scenario"] == "thesis_dist2"].set_index("controller")
    # perturbation estimation beats the plain SMC on a disturbance case
    assert d2.loc["smc_pe", "rank"] == 1 and d2.loc["smc", "rank"] == 3
    hold = df[df["scenario"] == "hold_fixed"]
    assert hold["stationary_hold"].all() and hold["holds_still"].all()
    assert df[df["scenario"] == "thesis_dist2"]["hold_qd_rms_1"].isna().all()
    text = md.read_text()
    assert "## Fairness rule" in text and "K_s = K / phi = (240, 190)" in text
    assert "## `thesis_dist2`" in text and "## Holding still (regulation)" in text
    assert "![hold_fixed](hold_fixed.png)" in text
    for sc in ("thesis_dist2", "hold_fixed"):
        assert (tmp_path / f"{sc}.png").stat().st_size > 10_000


def test_unknown_controller_and_scenario(tmp_path):
    with pytest.raises(ParameterError, match="unknown controller `nope`"):
        run_comparison(["nope"], ["hold_fixed"], tmp_path, progress=False)
    with pytest.raises(ValueError, match="unknown scenario"):
        run_comparison(["smc"], ["no_such_case"], tmp_path, progress=False)


def test_figure_file_names_come_from_safe_stems():
    from armlab.compare import check_scenario_names, figure_stem
    from armlab.scenarios import load_scenario

    assert figure_stem("dist2 / heavy") == "dist2___heavy"
    assert figure_stem("thesis_dist2") == "thesis_dist2"
    base = load_scenario("thesis_dist2")
    a, b = (base.with_overrides({"name": n}) for n in ("x/y", "x_y"))
    check_scenario_names([a, base])
    with pytest.raises(ParameterError, match="file name"):
        check_scenario_names([a, b], ["a.toml", "b.toml"])
