"""Each command's HTML page opened in headless Chromium, as a user would open the file.

For every page kind: no request leaves the page (only ``file://`` and ``data:`` URLs are
requested; anything else is aborted and recorded), the console shows no error, every
expected plot is drawn with the expected number of traces (counted from the data the page
was made of, independently of the page builder) and axis titles that carry units, and a
screenshot is saved.  On the ``simulate`` page the time slider moves the arm; on the
``compare`` and ``compare --tuned`` pages a click on a header sorts the ranking table; the
tuned page marks each controller's Pareto class and broken constraints.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from tests.browser.conftest import SCREENSHOTS

from armlab.metrics import METRIC_UNITS

UNIT = re.compile(r"\([^()]+\)\s*$")

#: What the page says of each plot: id, trace count, axis titles, and the arm trace.
PLOTS_JS = """() => Array.from(document.querySelectorAll('.js-plotly-plot')).map(g => ({
  id: g.id,
  traces: g.data.length,
  drawn: g.querySelectorAll('.main-svg').length,
  titles: Object.keys(g.layout).filter(k => /^[xy]axis\\d*$/.test(k)).map(
    k => [k, (g.layout[k].title && g.layout[k].title.text) || '', g._fullLayout[k].type]),
}))"""


class Opened:
    """A page opened in the browser, with what it requested and logged."""

    def __init__(self, browser, path: Path) -> None:
        self.requests: list[str] = []
        self.blocked: list[str] = []
        self.errors: list[str] = []
        page = browser.new_page()
        self.page = page

        def route(r):
            url = r.request.url
            if url.startswith(("file://", "data:")):
                r.continue_()
            else:
                self.blocked.append(url)
                r.abort()

        page.route("**/*", route)
        page.on("request", lambda req: self.requests.append(req.url))
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.path = Path(path)
        page.goto(self.path.resolve().as_uri())
        page.wait_for_function(
            "() => window.Plotly !== undefined && Array.from(document.querySelectorAll("
            "'.plotly-graph-div')).every(g => g._fullLayout && g.querySelector('.main-svg'))"
        )
        self.plots = {p["id"]: p for p in page.evaluate(PLOTS_JS)}

    def check(self, expected: dict[str, int], shot: str) -> None:
        """No network, no console error, ``expected`` plots with their trace counts and
        unit-carrying axis titles; a screenshot ``shot``.png."""
        assert self.blocked == [], f"requests that left the page: {self.blocked}"
        assert all(u.startswith(("file://", "data:")) for u in self.requests), self.requests
        assert self.errors == [], f"console errors: {self.errors}"
        from plotly.offline import get_plotlyjs

        head = get_plotlyjs()[:300]  # plotly.js inlined, once
        assert self.path.read_text(encoding="utf-8").count(head) == 1
        assert set(expected) <= set(self.plots), (sorted(expected), sorted(self.plots))
        for div, n in expected.items():
            p = self.plots[div]
            assert p["traces"] == n, (div, p["traces"], n)
            assert p["drawn"] >= 1, f"{div} has no SVG drawn"
            xs = [t for k, t, _ in p["titles"] if k.startswith("x") and t]
            ys = [t for k, t, _ in p["titles"] if k.startswith("y") and t]
            assert xs and ys, f"{div}: axis titles {p['titles']}"
            for _, t, kind in p["titles"]:  # a category axis (names, not numbers) has no unit
                if t and kind != "category":
                    assert UNIT.search(t), f"{div}: axis title {t!r} has no unit"
        # every link to a file (the full data, the other outputs) points to one beside it
        hrefs = self.page.evaluate(
            "() => Array.from(document.querySelectorAll('a[href]'))"
            ".map(a => a.getAttribute('href'))"
        )
        files = [h for h in hrefs if not h.startswith("#")]
        assert files, "the page links no file"
        for h in files:
            assert (self.path.parent / h).is_file(), f"dead link {h!r}"
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        path = SCREENSHOTS / f"{shot}.png"
        self.page.screenshot(path=str(path), full_page=False)
        assert path.stat().st_size > 10_000
        print(f"screenshot: {path}")

    def close(self) -> None:
        self.page.close()


@pytest.fixture
def opened(browser):
    pages: list[Opened] = []

    def open_(path: Path) -> Opened:
        o = Opened(browser, path)
        pages.append(o)
        return o

    yield open_
    for o in pages:
        o.close()


def _arm(page) -> list[list[float]]:
    return page.evaluate(
        "() => { const g = document.getElementById('arm'); "
        "return [Array.from(g.data[0].x), Array.from(g.data[0].y)]; }"
    )


def test_simulate_page(simulated, opened):
    out, res = simulated
    page = out / "simulate.html"
    assert page.is_file()
    has_est = int(np.isfinite(res.estimate).any(axis=0).sum())
    has_phi = int(np.isfinite(res.info["boundary"]).sum())
    expected = {
        "angles": 4,
        "error": 2,
        "torque": 4,
        "sliding": 2 + has_phi,
        "disturbance": 2 + has_est,
        "phase": 2,
        "arm": 3,
    }
    o = opened(page)
    o.check(expected, "simulate")
    text = o.page.inner_text("body")
    assert "timeseries.csv" in text and res.status in text
    # the slider moves the arm: click 3/4 along its rail; the arm drawn is then the plant's
    # links at q(t) of a sample of the run (computed here from the run, not read from the
    # page) with t in the last half of the 1 s run, and the slider shows that t
    l1, l2 = res.info["plant"]["l1"], res.info["plant"]["l2"]
    x1, y1 = l1 * np.cos(res.q[:, 0]), l1 * np.sin(res.q[:, 0])
    arms = np.stack(
        [
            np.stack([0 * x1, x1, x1 + l2 * np.cos(res.q.sum(1))], 1),
            np.stack([0 * y1, y1, y1 + l2 * np.sin(res.q.sum(1))], 1),
        ],
        1,
    )

    def shown() -> tuple[float, float, float]:
        """(distance to the nearest arm of the run, its time, the slider's time)."""
        xy = np.asarray(_arm(o.page))
        d = np.abs(arms - xy).max(axis=(1, 2))
        label = o.page.evaluate(
            "() => { const s = document.getElementById('arm')._fullLayout.sliders[0]; "
            "return s.steps[s.active].label; }"
        )
        return float(d.min()), float(res.t[int(np.argmin(d))]), float(label)

    # the arm waits at t = 0 until the user moves the slider (no animation on opening)
    o.page.wait_for_timeout(1500)
    before = _arm(o.page)
    d0, t0, label0 = shown()
    assert d0 < 2e-3 and label0 == 0.0 and t0 < 0.01, (d0, t0, label0)
    o.page.locator("#arm .slider-rail-rect").scroll_into_view_if_needed()
    rail = o.page.locator("#arm .slider-rail-rect").bounding_box()
    o.page.mouse.click(rail["x"] + 0.75 * rail["width"], rail["y"] + rail["height"] / 2)
    for _ in range(100):  # the frame is drawn asynchronously: wait for it (at most 10 s)
        after = _arm(o.page)
        d1, t1, label1 = shown()
        if after != before and 0.5 < t1 and abs(t1 - label1) < 0.01:
            break  # arrived (the slider may pass through other steps on its way)
        o.page.wait_for_timeout(100)
    assert after != before
    assert d1 < 2e-3 and 0.5 < t1 < 1.0 and abs(t1 - label1) < 0.01, (d1, t1, label1)
    o.page.locator("#arm").scroll_into_view_if_needed()
    o.page.screenshot(path=str(SCREENSHOTS / "simulate_arm.png"))
    # play runs the animation from the slider's frame on, pause stops it; interrupting an
    # animation gives no page error (plotly's own buttons left its promise unhandled)
    active = "() => document.getElementById('arm')._fullLayout.sliders[0].active"
    start = o.page.evaluate(active)  # 3/4 along: 600 ms of play stays before the end
    o.page.locator("#arm-play").click()
    o.page.wait_for_timeout(600)
    o.page.locator("#arm-pause").click()
    o.page.wait_for_timeout(300)
    paused = o.page.evaluate(active)
    o.page.wait_for_timeout(600)
    assert paused > start and o.page.evaluate(active) == paused, (start, paused)
    o.page.locator("#arm-play").click()
    o.page.wait_for_timeout(200)
    o.page.locator("#arm-pause").click()
    o.page.wait_for_timeout(300)
    assert o.errors == [], f"page errors on play / pause: {o.errors}"


def test_compare_page(compared, opened):
    df = pd.read_csv(compared / "comparison.csv")
    scens = list(dict.fromkeys(df["scenario"]))
    finished = {s: int((df[df["scenario"] == s]["status"] == "finished").sum()) for s in scens}
    expected = {"tradeoff": 2}
    for k, s in enumerate(scens):
        expected[f"error-{k}"] = 2 * finished[s]
        expected[f"torque-{k}"] = 2 * finished[s]
    o = opened(compared / "comparison.html")
    o.check(expected, "compare")
    rows = o.page.locator("#ranking-table tbody tr")
    assert rows.count() == len(df)
    # sorting: a click on "controller" orders the rows by it, a second click reverses
    col = 1
    o.page.locator("#ranking-table th").nth(col).click()
    names = [rows.nth(i).locator("td").nth(col).inner_text() for i in range(rows.count())]
    assert names == sorted(names)
    o.page.locator("#ranking-table th").nth(col).click()
    names = [rows.nth(i).locator("td").nth(col).inner_text() for i in range(rows.count())]
    assert names == sorted(names, reverse=True)


def test_sweep_page(swept, opened):
    summary = json.loads((swept / "summary.json").read_text())
    o = opened(swept / "summary.html")
    expected = {"map": 1, "rate-0": 3, "rate-1": 3, "hist-0": 1, "hist-1": 1}
    o.check(expected, "sweep")
    # hovering gives the cell's runs and the replay command of its worst run
    cells = o.page.evaluate("() => document.getElementById('map').data[0].customdata")
    flat = [c for row in cells for c in row if c]
    assert len(flat) == 6  # 3 masses x 2 amplitudes
    assert all("replay (from the sweep folder): armlab simulate" in c for c in flat)
    assert sum(c.count("run ") for c in flat) >= summary["n_runs"]
    for c in flat:
        toml = re.search(r"armlab simulate (\S+\.toml)", c).group(1)
        assert (swept / toml).is_file()
    # a click on a cell shows its text and a link to its worst run's scenario file
    o.page.locator("#map").scroll_into_view_if_needed()
    box = o.page.locator("#map .nsewdrag").first.bounding_box()
    o.page.mouse.click(box["x"] + 0.5 * box["width"], box["y"] + 0.5 * box["height"])
    o.page.wait_for_function("() => document.querySelector('#map-link a') !== null",
                             timeout=10_000)  # fmt: skip
    href = o.page.locator("#map-link a").get_attribute("href")
    assert (swept / href).is_file() and href in o.page.inner_text("#map-details")
    assert o.errors == []


def test_tune_page(tuned, opened):
    out, _ = tuned
    trials = pd.read_csv(out / "trials.csv")
    assert (trials["state"] == "complete").sum() == 4
    best = json.loads((out / "best.json").read_text())
    held = best["validation_values"] is not None
    o = opened(out / "report.html")
    # convergence: feasible, infeasible, best so far (+ the held-out value); validation: 2
    # objectives x (training, held-out)
    expected = {"convergence": 3 + held, "pareto": 2, "validation": 2 * (1 + held)}
    if (out / "importances.csv").is_file():
        expected["importances"] = 2
    o.check(expected, "tune")
    # the validation has a panel per objective, its y axis titled with that objective's unit
    ys = [t for k, t, _ in o.plots["validation"]["titles"] if k.startswith("y") and t]
    units = (METRIC_UNITS["rms_error_after"], METRIC_UNITS["torque_variation"])  # MULTI's
    assert ys == [f"{n} ({u})" for n, u in zip(best["objectives"], units, strict=True)], ys


def test_reproduce_page(reproduced, opened):
    out, mpl = reproduced
    from matplotlib.collections import PathCollection

    def drawn(ax) -> int:  # lines and scatter sets with data
        lines = [ln for ln in ax.get_lines() if np.asarray(ln.get_xydata()).size]
        pts = [c for c in ax.collections if isinstance(c, PathCollection) and len(c.get_offsets())]
        return len(lines) + len(pts)

    expected = {f"f-{stem}": sum(drawn(ax) for ax in fig.axes) for stem, fig in mpl.items()}
    o = opened(out / "report.html")
    o.check(expected, "reproduce")
    toc = o.page.locator("nav.toc a")
    assert toc.count() == 2
    for i in range(toc.count()):
        href = toc.nth(i).get_attribute("href")
        assert o.page.locator(href).count() == 1
    assert o.page.locator("strong.pass").count() >= 1
    assert o.page.locator("a[href='fig6_13.png']").count() == 1


def test_without_a_browser_the_tests_fail_saying_how_to_get_one(monkeypatch):
    from tests.browser.conftest import chromium

    monkeypatch.setenv("ARMLAB_CHROMIUM", "/nonexistent/chromium")
    with pytest.raises(pytest.fail.Exception, match="apt-get install -y chromium chromium-driver"):
        chromium()


def test_tuned_compare_page(tuned_compared, opened):
    out = tuned_compared
    df = pd.read_csv(out / "tuned_comparison.csv")
    evaluated = df[df["heldout_objective"].notna()]
    # one trace per Pareto class present among the evaluated controllers with finite metrics
    expected = {}
    for div, col in (
        ("pareto-tv", "torque_variation_mean"),
        ("pareto-energy", "control_energy_mean"),
    ):
        ok = evaluated[np.isfinite(evaluated[["rms_error_after_mean", col]]).all(axis=1)]
        classes = {p if p in ("non-dominated", "dominated") else "breaks" for p in ok["pareto"]}
        expected[div] = len(classes)
    o = opened(out / "tuned_comparison.html")
    o.check({k: v for k, v in expected.items() if v}, "tuned_compare")
    for div in expected:  # axis titles: error (rad) against torque variation / energy
        titles = {k[0]: t for k, t, _ in o.plots[div]["titles"] if t}
        assert titles["x"].endswith("(rad)"), titles
        assert titles["y"].endswith("(N m/s)" if div == "pareto-tv" else "(N^2 m^2 s)"), titles
        # every evaluated controller is a labelled point whose hover carries its gains
        pts = o.page.evaluate(
            f"() => document.getElementById('{div}').data.flatMap("
            "d => d.text.map((t, i) => [t, d.customdata[i][1]]))"
        )
        assert sorted(t for t, _ in pts) == sorted(evaluated["controller"])
        for name, gains in pts:
            g = json.loads(df.set_index("controller").loc[name, "gains"])
            assert set(g) and all(f"{k} = " in gains for k in g), (name, gains)
    text = o.page.inner_text("#protocol ~ ul")
    assert "trials each" in text and "held-out" in text
    # constraint status: each controller's broken constraints (the CSV) marked broken
    status = o.page.locator("#constraints-table tbody tr")
    assert status.count() == len(df)
    heads = o.page.locator("#constraints-table th").all_inner_texts()
    assert any("peak_torque" in h for h in heads) and "runs not finished" in heads
    for i in range(status.count()):
        cells = status.nth(i).locator("td").all_inner_texts()
        row = df[df["controller"] == cells[0]].iloc[0]
        if pd.notna(row["heldout_objective"]):  # evaluated on the held-out ensemble
            broken = set(str(row["broken"]).split("; ")) if pd.notna(row["broken"]) else set()
            assert {h for h, c in zip(heads[1:], cells[1:], strict=True) if c == "broken"} == broken
    # the tune report of every tuned controller is linked
    for name in df["controller"]:
        assert o.page.locator(f"a[href='tuned/{name}/report.html']").count() == 1
    # sorting: a click on "controller" orders the rows, a second click reverses
    rows = o.page.locator("#ranking-table tbody tr")
    assert rows.count() == len(df)
    for reverse in (False, True):
        o.page.locator("#ranking-table th").nth(1).click()
        names = [rows.nth(i).locator("td").nth(1).inner_text() for i in range(rows.count())]
        assert names == sorted(names, reverse=reverse)


def test_tuned_compare_page_marks_every_pareto_class(tmp_path, opened):
    """A ``compare --tuned`` folder written by hand (no run): one controller of each kind
    (non-dominated, dominated, breaking the torque limit on the held-out ensemble, no
    feasible trial), so every class of the Pareto view and of the constraint table shows."""
    import csv
    import tomllib

    from tests.tune.conftest import write_study

    from armlab.html.tuned import write_tuned_page
    from armlab.tune.study import parse_tune_study

    study = write_study(tmp_path, trials=2, batch=2, peak=45.0)
    labels = [c.label for c in parse_tune_study(tomllib.loads(study.read_text())).constraints]
    peak = next(lab for lab in labels if "peak_torque" in lab)
    gains = json.dumps({"K": [10.0, 20.0], "lam": [5.0, 6.0]})
    rows = [  # (controller, feasible, broken, error, tv, energy)
        ("a", True, "", 0.1, 100.0, 400.0),
        ("b", True, "", 0.2, 200.0, 500.0),
        ("c", False, peak, 0.05, 50.0, 300.0),
    ]
    out = tmp_path / "out"
    for name in ("a", "b", "c", "d"):
        (out / "tuned" / name).mkdir(parents=True)
        (out / "tuned" / name / "study.toml").write_text(study.read_text())
    (out / "tuned" / "a" / "report.html").write_text("<p>a</p>")
    (out / "tuned_comparison.md").write_text(
        "# x\n\n## Protocol\n\n* 2 trials each.\n\n## Ranking\n"
    )
    cols = ["rank", "controller", "heldout_feasible", "broken", "heldout_objective",
            "training_objective", "rms_error_after_mean", "torque_variation_mean",
            "control_energy_mean", "peak_torque_max", "pareto", "feasible_trials", "trials",
            "gains"]  # fmt: skip
    feasible = [r for r in rows if r[1]]
    with open(out / "tuned_comparison.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for k, (n, ok, broken, e, tv, en) in enumerate(rows):
            dominated = any(
                o[3:] != (e, tv, en)
                and all(x <= y for x, y in zip(o[3:], (e, tv, en), strict=True))
                for o in feasible
            )
            p = ("dominated" if dominated else "non-dominated") if ok else "- (breaks a constraint)"
            w.writerow([k + 1, n, ok, broken, e, e, e, tv, en, 40.0, p, 1, 2, gains])
        w.writerow([4, "d", "", "", "", "", "", "", "", "", "- (breaks a constraint)", 0, 2, "{}"])
    write_tuned_page(out)
    o = opened(out / "tuned_comparison.html")
    o.check({"pareto-tv": 3, "pareto-energy": 3}, "tuned_compare_classes")
    for div in ("pareto-tv", "pareto-energy"):
        traces = o.page.evaluate(
            f"() => document.getElementById('{div}').data.map(d => [d.name, d.text])"
        )
        by = {name.split(" (")[0]: sorted(text) for name, text in traces}
        assert by == {
            "non-dominated": ["a"],
            "dominated": ["b"],
            "breaks a constraint on the held-out ensemble": ["c"],
        }
    cells = {
        r[0]: r[1:]
        for r in o.page.evaluate(
            "() => Array.from(document.querySelectorAll('#constraints-table tbody tr'))"
            ".map(r => Array.from(r.cells).map(c => c.textContent))"
        )
    }
    heads = o.page.locator("#constraints-table th").all_inner_texts()[1:]
    assert heads == [*labels, "runs not finished"]
    assert cells["c"] == ["broken" if h == peak else "kept" for h in heads]
    assert cells["a"] == cells["b"] == ["kept"] * len(heads)
    assert cells["d"] == ["not evaluated"] * len(heads)
    assert o.page.locator("a[href='tuned/a/report.html']").count() == 1
    assert o.page.locator("a[href^='tuned/b/']").count() == 0  # no report there: no link
