"""``armlab.html.view``: which command wrote a folder, the page it links, what it sums up.

The folders are laid out as the commands write them (their marker files), with small
contents; ``compare --tuned``'s files are those of :func:`armlab.compare.tuned` (the
columns of ``tuned_comparison.csv``, a ``tuned/<name>/`` study folder per controller).
"""

from __future__ import annotations

import csv
import json

import pytest

from armlab.html import view

TUNED_COLS = ["rank", "controller", "heldout_feasible", "broken", "heldout_objective",
              "training_objective", "rms_error_after_mean", "torque_variation_mean",
              "control_energy_mean", "peak_torque_max", "pareto", "feasible_trials", "trials",
              "gains"]  # fmt: skip


def _tuned_folder(root, with_plain_comparison=False):
    out = root / "cmp"
    for name in ("smc", "pid"):
        d = out / "tuned" / name
        d.mkdir(parents=True)
        (d / "best.json").write_text(json.dumps({"number": 1, "params": {"K": 1.0},
                                                 "values": [0.1], "trials": 2}))  # fmt: skip
    (out / "tuned" / "smc" / "report.html").write_text("<p>smc</p>")
    with open(out / "tuned_comparison.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(TUNED_COLS)
        w.writerow([1, "smc", True, "", 0.0123, 0.01, 0.01, 5.0, 7.0, 40.0, "non-dominated",
                    2, 2, "{}"])  # fmt: skip
        w.writerow([2, "pid", "", "", "", "", "", "", "", "", "- (no feasible trial)", 0, 2,
                    "{}"])  # fmt: skip
    (out / "tuned_comparison.md").write_text("# Tuned comparison\n")
    (out / "tuned_comparison.html").write_text("<html></html>")
    (out / "tuned_pareto.png").write_bytes(b"\x89PNG\r\n\x1a\nfake")
    if with_plain_comparison:
        (out / "comparison.csv").write_text("controller,rank\nsmc,1\n")
        (out / "comparison.html").write_text("<html></html>")
    return out


@pytest.mark.parametrize("both", [False, True], ids=["tuned_only", "with_a_plain_comparison"])
def test_a_tuned_comparison_folder_is_recognised_and_links_its_page(tmp_path, both):
    out = _tuned_folder(tmp_path, with_plain_comparison=both)
    v = view(out)
    assert v.kind == "tuned"
    assert v.page == out / "tuned_comparison.html"
    assert v.studies() == [out / "tuned" / "pid", out / "tuned" / "smc"]
    html = v._repr_html_()
    assert 'href="' + (out / "tuned_comparison.html").as_posix() + '"' in html
    assert "comparison.html</a>" not in html.replace("tuned_comparison.html</a>", "")
    # the ranking, the feasible controller's objective, the infeasible one without
    assert "<td>smc</td>" in html and "<td>0.0123</td>" in html and "<td>pid</td>" in html
    assert "<td>-</td>" in html and "no feasible trial" in html
    # each controller's study, linked to its report where there is one
    studies = html.split("<p>studies")[1].split("</p>")[0]
    assert f'href="{(out / "tuned" / "smc" / "report.html").as_posix()}"' in studies
    assert "pid" in studies and "pid</a>" not in studies  # no report: no link
    assert 'alt="tuned_pareto.png"' in html
    # a study folder inside is a tune folder of its own
    assert view(out / "tuned" / "smc").kind == "tune"


def test_the_other_kinds_keep_their_page_and_an_unknown_folder_names_the_markers(tmp_path):
    cmp = tmp_path / "plain"
    cmp.mkdir()
    (cmp / "comparison.csv").write_text("controller,rank\nsmc,1\nsmc,2\npid,1\n")
    (cmp / "comparison.html").write_text("<html></html>")
    v = view(cmp)
    assert v.kind == "compare" and v.page == cmp / "comparison.html" and v.studies() == []
    assert "<td>1.5</td>" in v.summary()  # smc's mean rank
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="tuned_comparison.csv"):
        view(tmp_path / "empty")
    with pytest.raises(FileNotFoundError, match="no such output folder"):
        view(tmp_path / "missing")
