"""The ``armlab`` command: files in, files out.

Commands: ``scenarios``, ``show``, ``simulate``, ``animate``, ``reproduce``, ``compare``
and ``sweep``.  Every user error (an :class:`~armlab.errors.ArmlabError`, a ``ValueError``
from validation, a missing file) ends the command with one line ``error: ...`` on stderr
and exit code 2, never a traceback; a :class:`~armlab.errors.SamplingWarning` is one line
``warning: ...``.  Both are handled in one place, :func:`_handled`.

Files are written to a temporary name in the output folder and renamed when complete, so
an interrupted run leaves no half-written file behind.
"""

from __future__ import annotations

import functools
import json
import math
import sys
import tomllib
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from armlab.errors import ArmlabError, SamplingWarning
from armlab.files import Terminated, atomic_write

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
    if out.exists() and not out.is_dir():
        raise ArmlabError(f"--out {out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    return out


def atomic_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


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
    from armlab.scenarios import load_scenario

    sc = load_scenario(scenario)
    return sc.with_overrides(overrides) if overrides else sc


def _time_overrides(sc, t_final: float | None, control_rate: float | None) -> dict[str, Any]:
    ov: dict[str, Any] = {}
    if control_rate is not None:
        ov["sim.control_rate"] = control_rate
    if t_final is not None:
        ov["sim.t_final"] = t_final
        if t_final < sc.sim.transient:
            ov["sim.transient"] = 0.5 * t_final
            _err(
                f"note: t_final {t_final:g} s is shorter than the transient "
                f"{sc.sim.transient:g} s; the *_after metrics start at {0.5 * t_final:g} s"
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
    return _json_safe(
        {
            "scenario": info.get("scenario"),
            "status": result.status,
            "success": result.success,
            "message": result.message,
            "joints": ["joint 1", "joint 2"],
            "metrics": {k: list(v) for k, v in result.metrics.items()},
            "units": {k: METRIC_UNITS.get(k, "") for k in result.metrics},
            "settings": {
                k: info.get(k)
                for k in ("t_final", "dt", "control_rate", "transient", "seed", "record_every")
                if k in info
            },
            "note": "NaN values are written as null; *_after metrics use t >= transient; "
            "metrics use every control sample (record_every thins the time series only) "
            "and are null when the run did not finish",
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
    from rich.console import Console
    from rich.table import Table

    from armlab.metrics import METRIC_UNITS

    table = Table(title=f"metrics: {result.info.get('scenario', '')}")
    table.add_column("metric")
    table.add_column("joint 1", justify="right")
    table.add_column("joint 2", justify="right")
    table.add_column("unit")
    for k in ("rms_error", "max_error_after", "peak_torque", "torque_variation", "hf_share",
              "reaching_time"):  # fmt: skip
        if k in result.metrics:
            v = result.metrics[k]
            table.add_row(k, f"{v[0]:.4g}", f"{v[1]:.4g}", METRIC_UNITS.get(k, ""))
    Console().print(table)


SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override a value: KEY=VALUE with a dotted key, e.g. plant.m1=1.2"),
]


# --------------------------------------------------------------------------- commands


@app.callback()
def _root(
    version: Annotated[bool, typer.Option("--version", help="Print the version and exit.")] = False,
) -> None:
    """armlab: sliding mode control of a two-link arm, the thesis reproduced and beyond."""
    if version:
        from armlab import __version__

        typer.echo(f"armlab {__version__}")
        raise typer.Exit(0)


@app.command("scenarios")
@_handled
def scenarios_cmd() -> None:
    """List the built-in scenarios (the seven thesis cases first)."""
    from rich.console import Console
    from rich.table import Table

    from armlab.scenarios import builtin_names, load_scenario

    table = Table(title="built-in scenarios (armlab show NAME prints one)")
    table.add_column("name", no_wrap=True)
    table.add_column("description")
    for name in builtin_names():
        table.add_row(name, load_scenario(name).description)
    Console(width=max(100, Console().width)).print(table)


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
) -> None:
    """Simulate one scenario; write timeseries.csv, metrics.json, scenario.toml and plot.png.

    Exit codes: 0 finished, 2 bad input (nothing run), 3 ran but did not finish (diverged
    or left the state limits; the files hold the run up to the failure).
    """
    if fmt not in ("csv", "parquet"):
        raise ArmlabError(f"--format must be csv or parquet, got {fmt!r}")
    sc = _load(scenario, _parse_set(set_))
    ov = _time_overrides(sc, t_final, control_rate)
    if ov:
        sc = sc.with_overrides(ov)
    n_ctrl = sc.sim_config().n_ctrl
    stride = every or sc.sim.record_every or max(1, -(-n_ctrl // (DEFAULT_MAX_ROWS - 1)))
    try:
        result = sc.simulate(record_every=stride)
        out = _out_dir(out)
        files = write_result(result, sc, out, svg=svg, fmt=fmt, plot=plot)
    except Terminated:
        _err("error: terminated")
        raise typer.Exit(EXIT_TERMINATED) from None
    if not quiet and result.success:
        _metrics_table(result)
    typer.echo(f"wrote {', '.join(f.name for f in files)} to {out}")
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
    from armlab.plots.animate import animate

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
) -> None:
    """Run every thesis case; write the figures 4.1-4.6 and 6.5-6.20, metrics.csv, report.md."""
    from armlab.report.reproduce import reproduce

    report = reproduce(_out_dir(out), svg=svg, progress=progress, quick=quick)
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
) -> None:
    """Run several controllers on several scenarios and write a comparison."""
    run_comparison = _feature("armlab.compare", "run_comparison", "compare")
    try:
        path = run_comparison(_names(controllers, "all"), _names(scenarios, "thesis"),
                              _out_dir(out))  # fmt: skip
    except Terminated:
        _err("error: terminated")
        raise typer.Exit(EXIT_TERMINATED) from None
    typer.echo(f"wrote {path}")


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
) -> None:
    """Run a Monte Carlo / grid sweep of a study file (resumable Parquet output)."""
    run_sweep = _feature("armlab.batch", "run_sweep", "sweep")
    if not study.is_file():
        raise ArmlabError(f"{study}: no such study file")
    path = run_sweep(study, out, workers=workers, scheduler=scheduler, resume=resume)
    typer.echo(f"wrote {path}")


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``armlab`` console script."""
    app(args=argv, prog_name="armlab")
