"""The ``armlab`` command: files in, files out.

Commands: ``scenarios``, ``controllers``, ``metrics``, ``show``, ``simulate``, ``animate``,
``reproduce``, ``compare``, ``sweep`` and ``tune``.  The listings print a table on a terminal, plain
tab-separated lines in a pipe and JSON with ``--json`` (:mod:`armlab.cli.listing`).  Every
command checks its inputs and its output path before it simulates or writes anything
(:mod:`armlab.cli.checks`).  Every user error (an :class:`~armlab.errors.ArmlabError`, a
``ValueError`` from validation, a missing file) ends the command with one line
``error: ...`` on stderr and exit code 2, never a traceback; a
:class:`~armlab.errors.SamplingWarning` is one line ``warning: ...``.  Both are handled in
one place, :func:`_handled`.

Files are written to a temporary name in the output folder and renamed when complete, so
an interrupted run leaves no half-written file behind.
"""

from __future__ import annotations

import functools
import json
import math
import os
import sys
import tomllib
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from armlab.cli import checks
from armlab.cli.listing import emit
from armlab.errors import ArmlabError, SamplingWarning
from armlab.files import Terminated, atomic_text, atomic_write

app = typer.Typer(
    name="armlab",
    help="Design and test controllers of a two-link robot arm (thesis reproduction and beyond).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

#: Exit code of user errors (bad file, bad value, missing file), as click's usage errors.
EXIT_USER = 2
#: Exit code of a run that ran but did not finish (diverged, left the state limits); its
#: files are written (the trajectory up to the failure, metrics.json with the status).
EXIT_FAILED = 3
#: Exit code after SIGTERM (128 + 15), as a shell reports it.
EXIT_TERMINATED = 143

#: Rows of ``timeseries.*`` that ``armlab simulate`` writes at most by default (``--every``
#: and ``sim.record_every`` choose otherwise): a 20 s run at 10 kHz is written at 1 kHz.
DEFAULT_MAX_ROWS = 20_001


# --------------------------------------------------------------------------- plumbing


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _err(text: str) -> None:
    sys.stderr.write(_one_line(text) + "\n")
    sys.stderr.flush()


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    _err(f"warning: {message}")


def _handled(fn: Callable) -> Callable:
    """Run a command: user errors -> ``error: ...`` + exit 2, warnings -> ``warning: ...``."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with warnings.catch_warnings():
            warnings.simplefilter("default", SamplingWarning)
            warnings.showwarning = _show_warning
            try:
                return fn(*args, **kwargs)
            except (typer.Exit, typer.Abort):
                raise
            except (ArmlabError, ValueError, OSError) as exc:
                if isinstance(exc, ModuleNotFoundError):  # pragma: no cover - not an OSError
                    raise
                msg = str(exc) or type(exc).__name__
                if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in msg:
                    msg = f"{exc.filename}: {msg}"
                _err(f"error: {msg}")
                raise typer.Exit(EXIT_USER) from None
            except KeyboardInterrupt:
                _err("error: interrupted")
                raise typer.Exit(130) from None

    return wrapper


def _out_dir(out: Path) -> Path:
    """Check the output folder (:func:`checks.check_out_dir`), then create it."""
    checks.check_out_dir(out)
    out.mkdir(parents=True, exist_ok=True)
    return out


def _parse_set(items: list[str] | None) -> dict[str, Any]:
    """``["plant.m1=1.2", "controller.switch=sign"]`` -> overrides (values parsed as TOML)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ArmlabError(f"--set {item!r}: expected KEY=VALUE, e.g. --set plant.m1=1.2")
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        out[key] = value
    return out


def _load(scenario: str, overrides: dict[str, Any]):
    from armlab.scenarios import builtin_names, load_scenario

    checks.check_scenario_name(scenario, builtin_names())
    sc = load_scenario(scenario)
    return sc.with_overrides(overrides) if overrides else sc


def _time_overrides(transient: Any, t_final: float | None,
                    control_rate: float | None) -> dict[str, Any]:  # fmt: skip
    """The overrides of ``--t-final`` / ``--control-rate``; ``transient`` (s) is the one the
    scenario will have (a shorter ``t_final`` halves it, with a note)."""
    ov: dict[str, Any] = {}
    if control_rate is not None:
        ov["sim.control_rate"] = control_rate
    if t_final is not None:
        ov["sim.t_final"] = t_final
        if isinstance(transient, int | float) and t_final < transient:
            ov["sim.transient"] = 0.5 * t_final
            _err(
                f"note: t_final {t_final:g} s is shorter than the transient "
                f"{transient:g} s; the *_after metrics start at {0.5 * t_final:g} s"
            )
    return ov


def _json_safe(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_json_safe(x) for x in v]
    if hasattr(v, "tolist"):
        return _json_safe(v.tolist())
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


def metrics_document(result) -> dict[str, Any]:
    """The content of ``metrics.json``: per-joint metrics as lists, with their units."""
    from armlab.metrics import METRIC_UNITS

    info = result.info
    values = dict(result.metrics)
    note = ("NaN values are written as null; *_after and the chattering metrics use "
            "t >= transient; metrics use every control sample (record_every thins the time "
            "series only) and are null when the run did not finish; the chattering metrics "
            "(s_chatter_pp, q_chatter_pp, chatter_frequency, chatter_power) are computed "
            "after the run from every control sample, the angle's from the tracking error "
            "q - q_ref")  # fmt: skip
    if info.get("chatter_note"):
        note += "; " + info["chatter_note"]
    return _json_safe(
        {
            "scenario": info.get("scenario"),
            "status": result.status,
            "success": result.success,
            "message": result.message,
            "joints": ["joint 1", "joint 2"],
            "metrics": {k: list(v) for k, v in values.items()},
            "units": {k: METRIC_UNITS.get(k, "") for k in values},
            "settings": {
                k: info.get(k)
                for k in ("t_final", "dt", "control_rate", "transient", "seed", "record_every")
                if k in info
            },
            "note": note,
        }
    )


def write_result(
    result, scenario, out: Path, *, svg: bool = False, fmt: str = "csv", plot: bool = True
) -> list[Path]:
    """Write ``timeseries.csv`` (or ``.parquet``), ``metrics.json``, ``scenario.toml`` and
    (with ``plot``) ``plot.png``."""
    series = result.to_parquet if fmt == "parquet" else result.to_csv
    files = [
        atomic_write(out / f"timeseries.{fmt}", series),
        atomic_text(out / "metrics.json", json.dumps(metrics_document(result), indent=2) + "\n"),
        atomic_text(out / "scenario.toml", scenario.to_toml()),
    ]
    if not plot:
        return files
    import matplotlib

    matplotlib.use("Agg", force=False)
    fig = result.plot()
    files.append(atomic_write(out / "plot.png", lambda p: fig.savefig(p, dpi=110, format="png")))
    if svg:
        files.append(atomic_write(out / "plot.svg", lambda p: fig.savefig(p, format="svg")))
    return files


def _metrics_table(result) -> None:
    from armlab.metrics import METRIC_UNITS

    rows = []
    for k in ("rms_error", "max_error_after", "peak_torque", "torque_variation", "hf_share",
              "reaching_time", "s_chatter_pp", "q_chatter_pp", "chatter_frequency"):  # fmt: skip
        if k in result.metrics:
            v = result.metrics[k]
            rows.append({"metric": k, "joint 1": f"{v[0]:.4g}", "joint 2": f"{v[1]:.4g}",
                         "unit": METRIC_UNITS.get(k, "")})  # fmt: skip
    emit(rows, ["metric", "joint 1", "joint 2", "unit"],
         title=f"metrics: {result.info.get('scenario', '')}",
         justify_right=["joint 1", "joint 2"])  # fmt: skip


JsonOpt = Annotated[
    bool, typer.Option("--json", help="Print a JSON list of objects instead of a table.")
]

HtmlOpt = Annotated[
    bool,
    typer.Option("--html/--no-html", help="Also write an interactive HTML page beside the "
                 "other files (self-contained: works offline; docs/reports.md)."),
]

SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override a value: KEY=VALUE with a dotted key, e.g. plant.m1=1.2"),
]


# --------------------------------------------------------------------------- commands


ControllerFileOpt = Annotated[
    list[Path] | None,
    typer.Option("--controller-file", help="A Python file defining your own controller(s) "
                 "(docs/controllers.md); may be given more than once."),
]


def _controller_files(files: list[Path] | None) -> list[str]:
    """Load ``--controller-file`` files; return their controllers' names.

    The files are also named in ``ARMLAB_CONTROLLER_FILES`` so that Dask workers started
    from this process load them too.
    """
    from armlab.control.base import FILES_ENV
    from armlab.control.loader import load_controller_file

    names: list[str] = []
    paths = []
    for f in files or []:
        names.extend(c.name for c in load_controller_file(f))
        paths.append(str(Path(f).resolve()))
    if paths:
        old = os.environ.get(FILES_ENV)
        os.environ[FILES_ENV] = os.pathsep.join([*([old] if old else []), *paths])
    return names


def _print_version(value: bool) -> None:
    if value:
        from armlab import __version__

        typer.echo(f"armlab {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", help="Print the version and exit.", is_eager=True,
            callback=_print_version,
        ),
    ] = False,
) -> None:  # fmt: skip
    """armlab: sliding mode control of a two-link arm, the thesis reproduced and beyond."""


@app.command("scenarios")
@_handled
def scenarios_cmd(as_json: JsonOpt = False) -> None:
    """List the built-in scenarios, the seven thesis cases first: NAME<TAB>DESCRIPTION."""
    from armlab.scenarios import builtin_names, load_scenario

    rows = [
        {"name": name, "description": load_scenario(name).description}
        for name in builtin_names()
    ]
    emit(rows, ["name", "description"], as_json=as_json,
         title="built-in scenarios (armlab show NAME prints one)")  # fmt: skip


def _first_line(doc: str | None) -> str:
    line = (doc or "").strip().splitlines()[0] if (doc or "").strip() else ""
    return line.replace(" (module docstring)", "")


@app.command("controllers")
@_handled
def controllers_cmd(as_json: JsonOpt = False) -> None:
    """List the registered controllers: NAME<TAB>CLASS<TAB>DESCRIPTION."""
    from armlab.control import available, controller_class

    rows = []
    for name in available():
        cls = controller_class(name)
        rows.append({"name": name, "class": cls.__name__, "description": _first_line(cls.__doc__)})
    emit(rows, ["name", "class", "description"], as_json=as_json,
         title="controllers (the `type` of a scenario's [controller] table)")  # fmt: skip


#: One line per metric of ``metrics.json`` (the keys of :data:`armlab.metrics.METRIC_UNITS`).
METRIC_TEXT: dict[str, str] = {
    "rms_error": "root-mean-square joint error over the whole run",
    "max_error": "largest absolute joint error over the whole run",
    "rms_error_after": "root-mean-square joint error after the transient",
    "max_error_after": "largest absolute joint error after the transient",
    "iae": "integral of the absolute error",
    "itae": "integral of the time-weighted absolute error",
    "control_energy": "integral of the squared torque",
    "peak_torque": "largest absolute torque",
    "torque_variation": "total variation of the torque per second (chattering)",
    "hf_share": "share of the torque power above 10 Hz",
    "reaching_time": "time after which |s| <= phi holds for the rest of the run",
    "s_chatter_pp": "peak-to-peak of s above 10 Hz after the transient",
    "q_chatter_pp": "peak-to-peak of the tracking error above 10 Hz after the transient",
    "chatter_frequency": "dominant frequency of s above 10 Hz (Welch spectrum)",
    "chatter_power": "mean square of s above 10 Hz (Perez-Ventura & Fridman 2019)",
}


@app.command("metrics")
@_handled
def metrics_cmd(as_json: JsonOpt = False) -> None:
    """List the metrics of metrics.json, per joint: NAME<TAB>UNIT<TAB>DESCRIPTION."""
    from armlab.metrics import METRIC_UNITS

    rows = [
        {"name": k, "unit": unit, "description": METRIC_TEXT.get(k, "")}
        for k, unit in METRIC_UNITS.items()
    ]
    emit(rows, ["name", "unit", "description"], as_json=as_json,
         title="metrics (one value per joint; unit 1 = dimensionless)")  # fmt: skip


@app.command("show")
@_handled
def show_cmd(
    name: Annotated[str, typer.Argument(help="A built-in name or a scenario file.")],
    resolved: Annotated[
        bool, typer.Option("--resolved", help="Print every key with its default filled in.")
    ] = False,
) -> None:
    """Print a scenario as TOML, to copy and edit (built-ins with their thesis comments)."""
    from armlab.scenarios import builtin_names, builtin_text, load_scenario

    checks.check_scenario_name(name, builtin_names())
    sc = load_scenario(name)
    if name in builtin_names() and not resolved:
        typer.echo(builtin_text(name), nl=False)
    else:
        typer.echo(sc.to_toml(), nl=False)


@app.command("simulate")
@_handled
def simulate_cmd(
    scenario: Annotated[str, typer.Argument(help="A built-in name or a scenario TOML file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (created).")],
    svg: Annotated[bool, typer.Option("--svg", help="Also write plot.svg.")] = False,
    control_rate: Annotated[
        float | None, typer.Option("--control-rate", help="Controller rate (Hz).")
    ] = None,
    t_final: Annotated[float | None, typer.Option("--t-final", help="Duration (s).")] = None,
    set_: SetOpt = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No metrics table.")] = False,
    every: Annotated[
        int | None,
        typer.Option(
            "--every",
            min=1,
            help="Write every N-th control sample (default: "
            "sim.record_every, else at most 20001 rows); metrics use all samples.",
        ),
    ] = None,
    fmt: Annotated[
        str, typer.Option("--format", help="Time series file format: csv or parquet.")
    ] = "csv",
    plot: Annotated[
        bool, typer.Option("--plot/--no-plot", help="Write plot.png (most of a run's time).")
    ] = True,
    controller_file: ControllerFileOpt = None,
    html: HtmlOpt = True,
) -> None:
    """Simulate one scenario; write timeseries.csv, metrics.json, scenario.toml, plot.png
    and simulate.html.

    Exit codes: 0 finished, 2 bad input (nothing run), 3 ran but did not finish (diverged
    or left the state limits; the files hold the run up to the failure).  With
    ``--controller-file F``, the scenario runs the controller of F (if F defines one and
    the scenario names none of F's).
    """
    if fmt not in ("csv", "parquet"):
        raise ArmlabError(f"--format must be csv or parquet, got {fmt!r}")
    checks.check_out_dir(out)
    own = _controller_files(controller_file)
    # --set and the time options are checked together (--set sim.dt=... with a
    # --control-rate that fits it only is valid)
    set_ov = _parse_set(set_)
    sc = _load(scenario, {})
    ov = {**set_ov, **_time_overrides(set_ov.get("sim.transient", sc.sim.transient), t_final,
                                      control_rate)}  # fmt: skip
    if ov:
        sc = sc.with_overrides(ov)
    if own and sc.controller.type not in own:
        if len(own) > 1:
            raise ArmlabError(f"--controller-file defines {len(own)} controllers "
                              f"({', '.join(own)}): choose one with "
                              f"--set controller.type=NAME")  # fmt: skip
        own_file = str(Path(controller_file[0]).resolve())
        sc = sc.with_overrides({"controller.type": own[0], "controller.file": own_file})
    n_ctrl = sc.sim_config().n_ctrl
    stride = every or sc.sim.record_every or max(1, -(-n_ctrl // (DEFAULT_MAX_ROWS - 1)))
    try:
        result = sc.simulate(record_every=stride)
        out = _out_dir(out)
        files = write_result(result, sc, out, svg=svg, fmt=fmt, plot=plot)
        if html:
            from armlab.html.simulate import write_simulate_page

            data = f"timeseries.{fmt}"
            files.append(write_simulate_page(
                result, out, data_file=data,
                files=tuple(f.name for f in files if f.name != data)))  # fmt: skip
    except Terminated:
        _err("error: terminated")
        raise typer.Exit(EXIT_TERMINATED) from None
    if not quiet and result.success:
        _metrics_table(result)
    typer.echo(f"wrote {', '.join(f.name for f in files)} to {out}")
    if result.info.get("chatter_note"):
        _err(f"warning: {sc.name}: {result.info['chatter_note']} (metrics.json: null)")
    if not result.success:
        last = f"t = {result.t[-1]:g} s" if result.t.size else "no sample"
        _err(f"error: {sc.name}: simulation {result.message}; the files hold the run up to "
             f"{last} (exit {EXIT_FAILED})")  # fmt: skip
        raise typer.Exit(EXIT_FAILED)


@app.command("animate")
@_handled
def animate_cmd(
    scenario: Annotated[str, typer.Argument(help="A built-in name or a scenario TOML file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="The GIF file to write.")],
    fps: Annotated[float, typer.Option("--fps", help="Frames per second of playback.")] = 20.0,
    duration_s: Annotated[
        float | None,
        typer.Option("--duration-s", help="Simulated seconds to show (default: the whole run)."),
    ] = None,
    speed: Annotated[
        float, typer.Option("--speed", help="Simulated seconds per second of playback.")
    ] = 1.0,
    size: Annotated[int, typer.Option("--size", help="Width = height in pixels.")] = 480,
    set_: SetOpt = None,
) -> None:
    """Draw the arm moving, with its reference tip path, as an animated GIF."""
    from armlab.plots.animate import animate, check_options

    checks.check_out_file(out, ".gif")
    check_options(fps=fps, speed=speed, size=size)
    sc = _load(scenario, _parse_set(set_))
    if duration_s is not None:
        if not (duration_s > 0 and math.isfinite(duration_s)):
            raise ArmlabError(f"--duration-s must be a number > 0, got {duration_s!r}")
        if duration_s < sc.sim.t_final:
            ov = {"sim.t_final": duration_s}
            if sc.sim.transient > duration_s:
                ov["sim.transient"] = duration_s
            sc = sc.with_overrides(ov)
    result = sc.simulate()
    out = Path(out)
    if out.parent != Path(""):
        out.parent.mkdir(parents=True, exist_ok=True)
    path = animate(result, out, fps=fps, speed=speed, size=size)
    typer.echo(f"wrote {path}")


@app.command("reproduce")
@_handled
def reproduce_cmd(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (created).")],
    svg: Annotated[bool, typer.Option("--svg", help="Also write every figure as SVG.")] = False,
    quick: Annotated[
        bool, typer.Option("--quick", help="Shorter runs (8 s) for a fast check.")
    ] = False,
    progress: Annotated[bool, typer.Option(help="Show a progress display.")] = True,
    html: HtmlOpt = True,
) -> None:
    """Run every thesis case; write the figures 4.1-4.6 and 6.5-6.20, metrics.csv, report.md
    and report.html."""
    from armlab.report.reproduce import reproduce

    figures: dict[str, Any] = {}
    on_figure = None
    if html:
        from armlab.html.from_matplotlib import to_plotly

        def on_figure(stem: str, fig: Any) -> None:
            figures[stem] = to_plotly(fig, drawn=True)  # saved: laid out

    out = _out_dir(out)
    report = reproduce(out, svg=svg, progress=progress, quick=quick, on_figure=on_figure)
    if html:
        from armlab.html.reproduce import write_reproduce_page

        write_reproduce_page(out, figures)
    verdict = "PASS" if _report_passed(report) else "FAIL"
    typer.echo(f"wrote {report} ({verdict})")


def _report_passed(report: Path) -> bool:
    try:
        text = Path(report).read_text(encoding="utf-8")
    except OSError:
        return False
    return "**Overall: PASS**" in text


def _feature(module: str, name: str, command: str) -> Callable:
    """``module.name``, or one ``error:`` line and exit 1 if this installation lacks it."""
    import importlib

    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        _err(f"error: `armlab {command}` is not available in this installation ({exc})")
        raise typer.Exit(1) from None


def _names(value: str, keyword: str) -> list[str] | str:
    value = value.strip()
    if value == keyword:
        return value
    names = [v.strip() for v in value.split(",") if v.strip()]
    if not names:
        raise ArmlabError(f"expected a comma-separated list of names or `{keyword}`")
    return names


@app.command("compare")
@_handled
def compare_cmd(
    controllers: Annotated[
        str, typer.Option("--controllers", help="Comma-separated controller names, or `all`.")
    ] = "all",
    scenarios: Annotated[
        str, typer.Option("--scenarios", help="Comma-separated scenarios, or `thesis`.")
    ] = "thesis",
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("compare"),
    controller_file: ControllerFileOpt = None,
    tuned: Annotated[
        int | None, typer.Option("--tuned", min=1, help="Tune every controller with this "
                                 "many trials on one comparison study, then compare them "
                                 "on its held-out ensemble (docs/tuning.md).")
    ] = None,
    study: Annotated[
        Path | None, typer.Option("--study", help="With --tuned: the comparison study "
                                  "(default: armlab's compare_tuned.toml).")
    ] = None,
    html: HtmlOpt = True,
) -> None:
    """Run several controllers on several scenarios and write a comparison
    (comparison.csv, comparison.md, a PNG per scenario and comparison.html).

    The controllers of ``--controller-file`` files join the comparison.  With ``--tuned
    N`` each controller is first tuned (N trials, one study each in OUT/tuned/NAME/,
    resumable) on the ensemble, torque limit and chattering budget of one comparison
    study, and the ranking uses the constraints and the held-out ensemble.
    """
    if tuned is not None:
        if scenarios != "thesis":
            raise ArmlabError("--scenarios is not used with --tuned: the comparison study's "
                              "ensemble is (--study)")  # fmt: skip
        _tuned_compare(controllers, out, tuned, study, controller_file, html=html)
        return
    if study is not None:
        raise ArmlabError("--study is for --tuned only")
    run_comparison = _feature("armlab.compare", "run_comparison", "compare")
    checks.check_out_dir(out)
    own = _controller_files(controller_file)
    names, scs = _checked_compare(controllers, scenarios, out)
    names = list(dict.fromkeys([*names, *own]))
    keep = None
    if html:
        from armlab.html.compare import Overlays

        keep = Overlays()
    try:
        path = run_comparison(names, scs, _out_dir(out), on_results=keep)
        if keep is not None:
            from armlab.html.compare import write_compare_page

            write_compare_page(out, keep.results, overlay_points=keep.points)
    except Terminated:
        _err("error: terminated")
        raise typer.Exit(EXIT_TERMINATED) from None
    typer.echo(f"wrote {path}")


def _tuned_compare(controllers: str, out: Path, budget: int, study: Path | None,
                   controller_file: list[Path] | None, *, html: bool = True) -> None:  # fmt: skip
    """``armlab compare --tuned``: every input checked, then :func:`run_tuned_comparison`;
    with ``html`` each controller's tune page (``tuned/<name>/report.html``) and
    ``tuned_comparison.html``."""
    from armlab.control import available

    run = _feature("armlab.compare.tuned", "run_tuned_comparison", "compare --tuned")
    checks.check_out_dir(out)
    own = _controller_files(controller_file)
    names = _expand(_names(controllers, "all"), "all", available())
    checks.check_controllers(names, available())
    names = list(dict.fromkeys([*names, *own]))
    try:
        path = run(names, _out_dir(out), budget, study=study,
                   progress=lambda m: _err(f"armlab compare --tuned: {m}"))  # fmt: skip
        if html:
            from armlab.html.tune import write_tune_page
            from armlab.html.tuned import write_tuned_page

            for name in names:  # each tune page, unless up to date (a resumed study)
                folder = Path(out) / "tuned" / name
                best, page = folder / "best.json", folder / "report.html"
                if best.is_file() and (
                    not page.is_file() or page.stat().st_mtime < best.stat().st_mtime
                ):
                    write_tune_page(folder, folder / "study.toml")
            write_tuned_page(out)
    except Terminated:
        _err("error: terminated")
        raise typer.Exit(EXIT_TERMINATED) from None
    typer.echo(f"wrote {path}")


def _checked_compare(controllers: str, scenarios: str, out: Path) -> tuple[list[str], list]:
    """The controller names and the loaded scenarios of ``compare``, every input checked."""
    from armlab.compare import THESIS_SET
    from armlab.control import available

    checks.check_out_dir(out)
    names = _expand(_names(controllers, "all"), "all", available())
    checks.check_controllers(names, available())
    wanted = _expand(_names(scenarios, "thesis"), "thesis", THESIS_SET)
    scs = [_load(s, {}) for s in wanted]
    from armlab.compare import check_scenario_names

    check_scenario_names(scs, wanted)
    return names, scs


def _expand(names: list[str] | str, keyword: str, everything) -> list[str]:
    """``keyword`` (alone or in the list) stands for ``everything``; duplicates dropped."""
    items = [names] if isinstance(names, str) else names
    out = [x for n in items for x in (everything if n == keyword else [n])]
    return list(dict.fromkeys(out))


@app.command("sweep")
@_handled
def sweep_cmd(
    study: Annotated[Path, typer.Argument(help="A study TOML file (docs/sweeps.md).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")],
    workers: Annotated[
        int | None, typer.Option("--workers", help="Local Dask worker processes.")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler address tcp://HOST:PORT.")
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue an interrupted sweep in OUT.")
    ] = False,
    controller_file: ControllerFileOpt = None,
    html: HtmlOpt = True,
) -> None:
    """Run a Monte Carlo / grid sweep of a study file (resumable Parquet output; summary.md
    and summary.html).

    ``--controller-file F`` makes F's controllers available to the study (by name in
    ``controller.type``), in this process and in local Dask workers.
    """
    run_sweep = _feature("armlab.batch", "run_sweep", "sweep")
    if not study.is_file():
        raise ArmlabError(f"{study}: no such study file")
    _controller_files(controller_file)
    path = run_sweep(study, out, workers=workers, scheduler=scheduler, resume=resume)
    if html:
        from armlab.html.sweep import write_sweep_page

        write_sweep_page(out)
    typer.echo(f"wrote {path}")


@app.command("tune")
@_handled
def tune_cmd(
    study: Annotated[Path, typer.Argument(help="A tune study TOML file (docs/tuning.md).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (study.db, results).")],
    trials: Annotated[
        int | None, typer.Option("--trials", min=1, help="Trials to complete in all "
                                 "(default: the study's `trials`).")
    ] = None,
    workers: Annotated[
        int | None, typer.Option("--workers", min=1, help="Local processes working on the "
                                 "study at once (one study.db).")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler address tcp://HOST:PORT: "
                                 "this process keeps study.db, the cluster runs the batches.")
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue the study in OUT (interrupted trials "
                           "run again).")
    ] = False,
    progress: Annotated[bool, typer.Option(help="Print a line per batch of trials.")] = True,
    controller_file: ControllerFileOpt = None,
    html: HtmlOpt = True,
) -> None:
    """Tune a controller's gains over an ensemble of scenarios with Optuna.

    Writes OUT/study.db (Optuna RDB storage: resumable, shared by several processes), then
    best.toml, best.json, trials.csv, validation.csv (held-out ensemble), convergence.png,
    importances and, with several objectives, pareto.csv / pareto.png, report.md and
    report.html.
    """
    tune = _feature("armlab.tune", "tune", "tune")
    if not study.is_file():
        raise ArmlabError(f"{study}: no such tune study file")
    checks.check_out_dir(out)
    _controller_files(controller_file)
    try:
        result = tune(study, out, trials=trials, workers=workers, resume=resume,
                      progress=progress, scheduler=scheduler)  # fmt: skip
    except Terminated:
        _err("error: terminated")
        raise typer.Exit(EXIT_TERMINATED) from None
    best = result.best or {}
    if html and (out / "best.json").is_file():
        from armlab.html.tune import write_tune_page

        write_tune_page(out, study)
    if best.get("values") is not None:
        vals = ", ".join(f"{v:.6g}" for v in best["values"])
        held = best.get("validation_values")
        held_txt = f", held-out {', '.join(f'{v:.6g}' for v in held)}" if held else ""
        typer.echo(f"best trial {best['number']}: objective {vals}{held_txt}")
    elif best.get("note"):
        _err(f"warning: {best['note']}")
    typer.echo(f"{result.n_complete} trials complete; wrote {out / 'report.md'}")


@app.command("gain-formula")
@_handled
def gain_formula_cmd(
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (arms/, results).")],
    arms: Annotated[int, typer.Option("--arms", help="Arms of the fit.")] = 8,
    heldout: Annotated[int, typer.Option("--heldout", help="Arms held out of the fit.")] = 3,
    trials: Annotated[int, typer.Option("--trials", help="Tune trials per arm.")] = 48,
    members: Annotated[
        int, typer.Option("--members", help="Disturbance seeds (runs) per arm.")
    ] = 4,
    t_final: Annotated[
        float, typer.Option("--t-final", help="Run length (s); error after half of it.")
    ] = 6.0,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the arms and samplers.")] = 0,
    error_bound: Annotated[
        float, typer.Option("--error-bound", help="Max RMS error after the transient (rad).")
    ] = 0.01,
    torque_limit: Annotated[
        float, typer.Option("--torque-limit", help="Max peak torque (N m).")
    ] = 120.0,
    tv_bound: Annotated[
        float, typer.Option("--tv-bound", help="Max torque variation (N m/s).")
    ] = 1000.0,
    progress: Annotated[bool, typer.Option(help="Print a line per arm tuned.")] = True,
) -> None:
    """Tune the SMC on a set of arms and fit a formula for K, lambda, phi (thesis 7.2).

    Writes OUT/gain_formula.md (the formula, R^2 per gain, held-out check, range of
    validity), gain_formula.json, arms.csv, gain_formula.png and OUT/arms/arm_NNN/ (one
    resumable tune study per arm; run again with the same options to continue).
    """
    gain_formula = _feature("armlab.tune", "gain_formula", "gain-formula")
    checks.check_out_dir(out)
    try:
        result = gain_formula(out, arms=arms, heldout=heldout, trials=trials, members=members,
                              t_final=t_final, seed=seed, error_bound=error_bound,
                              torque_limit=torque_limit, tv_bound=tv_bound,
                              progress=(lambda m: _err(f"armlab gain-formula: {m}"))
                              if progress else None)  # fmt: skip
    except Terminated:
        _err("error: terminated")
        raise typer.Exit(EXIT_TERMINATED) from None
    from armlab.tune.gain_formula import formula_text

    for gain, text in formula_text(result.fits).items():
        typer.echo(f"{text}    (R^2 = {result.fits[gain].r2:.3f})")
    typer.echo(f"wrote {out / 'gain_formula.md'}")


@app.command("check-controller")
@_handled
def check_controller_cmd(
    file: Annotated[
        Path, typer.Argument(help="A Python file defining controller(s), or a registered name.")
    ],
    fast: Annotated[
        bool, typer.Option("--fast", help="Skip the simulations of the thesis cases.")
    ] = False,
) -> None:
    """Check the controllers of FILE (or a registered controller by name): declaration, law,
    and behaviour on the thesis cases.

    Prints one line per finding; exit code 0 when there is none, 1 when there are
    findings, 2 when the file cannot be loaded.
    """
    from armlab.control import available, check_controller, controller_class
    from armlab.control.loader import load_controller_file

    if not file.exists() and str(file) in available():
        classes = [controller_class(str(file))]
    else:
        classes = load_controller_file(file)
    bad = 0
    for cls in classes:
        report = check_controller(cls, simulate=not fast)
        typer.echo(str(report))
        bad += len(report.findings)
    if bad:
        raise typer.Exit(1)


def _compiling(message: str) -> None:
    _err(f"armlab: {message}")


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``armlab`` console script."""
    from armlab.sim import kernels

    kernels.on_compile = _compiling  # say once what is being compiled, and why it waits
    app(args=argv, prog_name="armlab")
