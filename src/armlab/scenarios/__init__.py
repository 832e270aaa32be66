"""Scenarios: TOML files describing one simulation case, and the built-in thesis cases.

>>> from armlab.scenarios import load_scenario
>>> sc = load_scenario("thesis_slow_sign")          # a built-in case
>>> sc.controller.params["K"]
[17.0, 15.0]
>>> sc2 = sc.with_overrides({"plant.m1": 1.2})       # validated again
>>> result = sc.simulate()                           # doctest: +SKIP

The format is documented in ``docs/scenarios.md``; :mod:`armlab.scenarios.schema` holds
the pydantic models.  Built-in cases (:func:`builtin_names`) ship as TOML files in
``armlab/scenarios/builtin/`` with comments citing the thesis.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from armlab.errors import ScenarioError
from armlab.scenarios.schema import Scenario, show, validate

__all__ = [
    "THESIS_CASES",
    "Scenario",
    "builtin_names",
    "builtin_text",
    "load_scenario",
    "parse_scenario",
]

#: The seven cases of docs/model.md section 3 (thesis ch. 6), in the thesis's order.
THESIS_CASES = (
    "thesis_slow_sign",
    "thesis_slow_sat",
    "thesis_fast",
    "thesis_dist1",
    "thesis_dist2",
    "thesis_dist3",
    "thesis_parametric",
)


def _builtin_dir():
    return resources.files("armlab.scenarios").joinpath("builtin")


def builtin_names() -> list[str]:
    """Names of the built-in scenarios: the thesis cases first, then the others sorted."""
    names = sorted(
        p.name[: -len(".toml")] for p in _builtin_dir().iterdir() if p.name.endswith(".toml")
    )
    first = [n for n in THESIS_CASES if n in names]
    return first + [n for n in names if n not in first]


def builtin_text(name: str) -> str:
    """The TOML text (with its comments) of the built-in scenario ``name``."""
    if name not in builtin_names():
        raise ScenarioError(
            f"unknown built-in scenario {show(name)}; built-ins: {', '.join(builtin_names())}"
        )
    return _builtin_dir().joinpath(f"{name}.toml").read_text(encoding="utf-8")


def parse_scenario(text: str, source: str = "scenario", default_name: str = "scenario",
                   base_dir: str | Path | None = None) -> Scenario:  # fmt: skip
    """Validate TOML ``text``; errors are one-line ScenarioErrors prefixed with ``source``.

    ``base_dir`` is the folder a relative ``controller.file`` is taken from (the scenario
    file's folder; default: the working directory); the scenario keeps it absolute.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    data.setdefault("name", default_name)
    ctrl = data.get("controller")
    if isinstance(ctrl, dict) and isinstance(ctrl.get("file"), str):
        f = Path(ctrl["file"]).expanduser()
        ctrl["file"] = str((Path(base_dir or ".") / f).resolve() if not f.is_absolute() else f)
    return validate(data, source)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name or a scenario TOML file.

    Parameters
    ----------
    name_or_path : str or Path
        A name of :func:`builtin_names` (e.g. ``"thesis_slow_sign"``) or the path of a
        TOML file (a file's ``name`` defaults to its stem).

    Raises
    ------
    ScenarioError
        Unknown name, unreadable file, bad TOML, or an invalid key or value; the message
        starts with the file name and names the key path, the value and what is allowed.
    """
    if isinstance(name_or_path, str) and name_or_path in builtin_names():
        return parse_scenario(builtin_text(name_or_path), name_or_path, name_or_path)
    path = Path(name_or_path)
    looks_like_file = isinstance(name_or_path, Path) or path.suffix or len(path.parts) > 1
    if not path.is_file():
        if looks_like_file:
            raise ScenarioError(f"{path}: no such scenario file")
        raise ScenarioError(
            f"unknown scenario {show(str(name_or_path))}: not a built-in name nor a file; "
            f"built-ins: {', '.join(builtin_names())}"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read the file ({exc})") from None
    return parse_scenario(text, str(path), path.stem, base_dir=path.parent)
