"""The sweep file of ``hhc sweep`` (what-if sweeps): which scenario keys vary, and how.

A sweep file is TOML validated here (pydantic, unknown keys and NaN/inf refused)::

    name = "delay-study"
    scenario = "paper-blocks"          # shipped scenario or TOML path
    case = "case3-combine-delay"       # optional: default the scenario's last case
    controller = "pi-eq30"             # optional design (hhc.controllers.design)
    set = { "plant.kind" = "published" }   # optional: keys every point sets
    mode = "grid"                      # or "random" with n_samples and seed
    [[parameters]]
    path = "actuator.delay_s"          # any dotted scenario key (the --set mechanism)
    values = [0.0, 0.1, 0.2]           # or start/stop/count (linspace); random: low/high

``grid`` takes the Cartesian product of the parameters' values (the first parameter
varies slowest); ``random`` draws ``n_samples`` points uniformly within each parameter's
[low, high) from ``numpy.random.default_rng(seed)``. ``resolution`` rounds every value to a
multiple of it (a delay must be a whole number of integration steps). Bad input raises
:class:`~hhc.errors.InputError` with one line naming the key, the value and what was expected.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from hhc.errors import InputError
from hhc.io import read_text
from hhc.scenarios.schema import DesignName, validation_message

__all__ = [
    "ParameterSpec",
    "SweepSpec",
    "parse_sweep",
    "load_sweep",
    "shipped_sweeps",
    "with_fixed_keys",
]


class _Spec(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, strict=True)


class ParameterSpec(_Spec):
    """One swept scenario key: explicit ``values``, a ``start``/``stop``/``count`` linspace
    (grid), or a ``low``/``high`` range (random). Values carry the key's unit."""

    path: str = Field(min_length=1, description="dotted scenario key, e.g. actuator.delay_s")
    values: list[Any] | None = Field(default=None, min_length=1)
    start: float | None = None
    stop: float | None = None
    count: int | None = Field(default=None, ge=1)
    low: float | None = None
    high: float | None = None
    resolution: float | None = Field(
        default=None, gt=0, description="round every value to a multiple of this"
    )


class SweepSpec(_Spec):
    """A validated sweep file (see the module docstring)."""

    name: str = Field(
        min_length=1,
        pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$",
        description="names the result files DIR/<name>.csv and .parquet",
    )
    description: str = ""
    scenario: str = Field(min_length=1)
    case: str | None = None
    controller: DesignName | None = None
    fixed: dict[str, Any] = Field(
        default_factory=dict,
        alias="set",
        description="keys every point sets (dotted path = TOML value), e.g. plant.kind",
    )
    mode: Literal["grid", "random"] = "grid"
    n_samples: int | None = Field(default=None, ge=1)
    seed: int | None = Field(default=None, ge=0)
    parameters: list[ParameterSpec] = Field(min_length=1)

    @property
    def paths(self) -> list[str]:
        """The swept keys, in file order (the table's parameter columns)."""
        return [p.path for p in self.parameters]

    @property
    def n_points(self) -> int:
        """How many points the sweep has, counted without making them."""
        if self.mode == "random":
            return int(self.n_samples or 0)
        return math.prod(
            len(p.values) if p.values is not None else int(p.count or 0) for p in self.parameters
        )

    def axis_values(self, index: int) -> list[Any]:
        """The grid values of parameter ``index`` (explicit values or the linspace)."""
        p = self.parameters[index]
        if p.values is not None:
            values = list(p.values)
        else:
            # the validator admits a parameter without values only with all three
            assert p.start is not None and p.stop is not None and p.count is not None
            # 12 significant digits: 0.3 rather than linspace's 0.30000000000000004
            values = [float(f"{v:.12g}") for v in np.linspace(p.start, p.stop, p.count)]
        return [_rounded(v, p.resolution) for v in values]

    def points(self) -> list[dict[str, Any]]:
        """Every point as {key path: value}, in point-index order."""
        if self.mode == "grid":
            axes = [self.axis_values(i) for i in range(len(self.parameters))]
            return [
                dict(zip(self.paths, combo, strict=False)) for combo in itertools.product(*axes)
            ]
        assert self.n_samples is not None  # the validator requires it in random mode
        rng = np.random.default_rng(self.seed)
        low = np.array([p.low for p in self.parameters])
        high = np.array([p.high for p in self.parameters])
        draws = rng.uniform(low, high, size=(self.n_samples, len(self.parameters)))
        return [
            {
                p.path: _rounded(float(v), p.resolution)
                for p, v in zip(self.parameters, row, strict=False)
            }
            for row in draws
        ]


def _rounded(value: Any, resolution: float | None) -> Any:
    if resolution is None or isinstance(value, (bool, str)):
        return value
    # round() of the quotient then one product: 0.3 stays 0.3 for a 0.001 resolution
    return round(round(value / resolution) * resolution, 12)


def _check(spec: SweepSpec, source: str) -> None:
    """The rules pydantic cannot say per field: which range keys each mode needs."""
    for i, p in enumerate(spec.parameters):
        key = f"parameters.{i}"
        linspace = (p.start, p.stop, p.count)
        given = [
            name
            for name in ("values", "start", "stop", "count", "low", "high")
            if getattr(p, name) is not None
        ]
        if spec.mode == "grid":
            if p.low is not None or p.high is not None:
                raise InputError(
                    f"{source}: key '{key}.low/high' with mode = 'grid': "
                    "expected values or start/stop/count (low/high are for mode = 'random')"
                )
            if p.values is None and None in linspace:
                raise InputError(
                    f"{source}: key '{key}' ({p.path}) has {given or 'no range'}: "
                    "expected values = [...] or all of start, stop, count"
                )
            if p.values is not None and any(v is not None for v in linspace):
                raise InputError(
                    f"{source}: key '{key}' ({p.path}) has both values and start/stop/count: expected one"
                )
            for j, v in enumerate(p.values or []):
                if isinstance(v, bool) or isinstance(v, str):
                    continue
                if not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise InputError(
                        f"{source}: key '{key}.values.{j}' = {v!r}: "
                        "expected a finite number, true/false or a string"
                    )
        else:
            if (
                p.low is None
                or p.high is None
                or p.values is not None
                or any(v is not None for v in linspace)
            ):
                raise InputError(
                    f"{source}: key '{key}' ({p.path}) has {given or 'no range'}: "
                    "expected exactly low and high with mode = 'random'"
                )
            if not p.low < p.high:
                raise InputError(
                    f"{source}: key '{key}.high' = {p.high!r}: expected a number > low = {p.low!r}"
                )
    if spec.mode == "random":
        for name in ("n_samples", "seed"):
            if getattr(spec, name) is None:
                raise InputError(
                    f"{source}: key '{name}' is missing: expected a whole number with mode = 'random'"
                )
    elif spec.n_samples is not None or spec.seed is not None:
        raise InputError(
            f"{source}: key 'n_samples/seed' with mode = 'grid': expected them only with mode = 'random'"
        )
    paths = spec.paths
    for key, value in spec.fixed.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"{source}: key 'set.{key}' = {value!r}: expected a finite number")
        if key in paths:
            raise InputError(
                f"{source}: key 'set.{key}' is also a swept parameter: expected it in one place"
            )
    if spec.controller is not None and "controller.design" in spec.fixed:
        raise InputError(
            f"{source}: key 'set.controller.design' and key 'controller' both given: expected one"
        )
    twice = sorted({p for p in paths if paths.count(p) > 1})
    if twice:
        raise InputError(
            f"{source}: key 'parameters' sweeps {twice} twice: expected each path once"
        )


def parse_sweep(data: dict[str, Any], source: str = "sweep file") -> SweepSpec:
    """Validate a sweep mapping; bad input raises :class:`InputError` (one line)."""
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as err:
        raise InputError(validation_message(err, source)) from None
    _check(spec, source)
    return spec


def with_fixed_keys(spec: SweepSpec, keys: dict[str, Any], what: str, source: str) -> SweepSpec:
    """``spec`` with ``keys`` added to the keys every point sets (its ``set`` table), e.g.
    the ``dt_s``/``tol_m`` of ``--tol``. A key the sweep sweeps, or sets to another value,
    is refused with one line naming ``what`` (the option that brought ``keys``)."""
    clash = sorted(
        k for k in keys if k in spec.paths or (k in spec.fixed and spec.fixed[k] != keys[k])
    )
    if clash:
        raise InputError(
            f"{what} sets {', '.join(f'{k} = {keys[k]!r}' for k in clash)}, which {source} "
            f"already sweeps or sets; expected the key in one place (drop {what} or the "
            "sweep's key)"
        )
    return spec.model_copy(update={"fixed": {**spec.fixed, **keys}})


def shipped_sweeps() -> dict[str, Any]:
    """{name: resource} of the sweep files shipped with hhc (``data/<name>.toml``)."""
    folder = resources.files("hhc.sweeps").joinpath("data")
    return {e.name.removesuffix(".toml"): e for e in folder.iterdir() if e.name.endswith(".toml")}


def load_sweep(name_or_path: str | Path) -> tuple[SweepSpec, str]:
    """Read and validate a sweep file (a path, or the name of a shipped one); returns it
    and its label for messages."""
    shipped = shipped_sweeps()
    if str(name_or_path) in shipped:
        entry = shipped[str(name_or_path)]
        text, source = entry.read_text(encoding="utf-8"), f"sweep '{name_or_path}'"
    else:
        path = Path(name_or_path)
        source = f"sweep file '{path}'"
        if not path.exists():
            raise InputError(
                f"{source}: no such file; expected a TOML file "
                f"or a shipped sweep ({', '.join(sorted(shipped))})"
            )
        text = read_text(path, source)  # UTF-8 (BOM accepted) or one line
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{source}: not valid TOML ({err})") from None
    return parse_sweep(data, source), source
