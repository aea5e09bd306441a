"""Standing crop over the ground: what a forward-looking sensor on a combine really sees.

The paper's ground (Section V) is bare. In a field the header cuts standing crop, and a
forward sensor 2-4 m ahead of the cutter bar looks at the crop canopy; only a share of its
returns pass between the stems to the ground. :class:`CropLayer` describes the crop along
the path with seeded spatial variation:

- the canopy height above the ground, ``mean_height_m`` (0.6-1.1 m for small grains) with
  a standard deviation ``height_std_m`` and a correlation length ``correlation_m``
  (first-order Gauss-Markov in distance, so patches of tall and short crop);
- the stubble left by the previous pass or lodged straw, up to ``stubble_height_m`` above
  the ground, which a share ``stubble_share`` of the non-canopy returns hits;
- the share of returns that reach the ground, ``ground_return_share`` on average, falling
  where the crop is dense: the density varies with the same Gauss-Markov process as the
  height (denser crop is taller), the share is ``ground_return_share * (1 - density_gain
  * d)`` with d the standardised deviation, clipped to [``min_ground_return_share``, 1].

All the defaults are chosen (not from the paper): a wheat crop of 0.85 m +- 0.1 m, a
20 % ground-return share (the test case of the sensor study), 10 % stubble returns of up to 0.15 m.

A profile sampled at ``dx_m`` over ``length_m`` is made once from the seed; positions
outside it take the nearest end (like the measured terrain).

A measured field can carry its crop instead (:class:`CropProfile`, from optional columns of
a terrain CSV, :func:`hhc.terrain.measured.read_terrain_csv`): the canopy height, the
ground-return share and the crop density along the path, each where the file gives it. A
density (any unit: plants/m^2, stems/m^2, kg/m^2) is standardised over the file and takes the
place of the seeded deviation d: it sets the canopy height and the ground share through the
same relations unless the file gives those too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from hhc.errors import check_number

__all__ = ["CropLayer", "CropProfile", "MAX_CROP_HEIGHT_M"]

#: Tallest canopy a crop layer may have, m (maize stands to 4 m; the schema's bound too).
MAX_CROP_HEIGHT_M = 5.0


@dataclass(frozen=True, eq=False)
class CropProfile:
    """Crop measured along the path: at ``distance_m`` (strictly increasing, m) the canopy
    height above the ground (m), the share of returns reaching the ground (0-1) and the
    crop density (any unit, >= 0), each None where not measured. Between the samples
    linear, outside them the nearest end."""

    distance_m: np.ndarray
    height_m: np.ndarray | None = None
    ground_return_share: np.ndarray | None = None
    density: np.ndarray | None = None
    name: str = "crop profile"

    def __post_init__(self) -> None:
        d = np.asarray(self.distance_m, dtype=float)
        checks = (
            ("height_m", 0.0, MAX_CROP_HEIGHT_M),
            ("ground_return_share", 0.0, 1.0),
            ("density", 0.0, math.inf),
        )
        for name, low, high in checks:
            v = getattr(self, name)
            if v is None:
                continue
            v = np.asarray(v, dtype=float)
            if v.shape != d.shape:
                raise ValueError(f"{self.name}: {name} has shape {v.shape}; expected {d.shape}")
            bad = np.flatnonzero(~(np.isfinite(v) & (v >= low) & (v <= high)))
            if bad.size:
                i = int(bad[0])
                raise ValueError(
                    f"{self.name}: {name}[{i}] = {v[i]!r}; expected a value in [{low:g}, {high:g}]"
                )
            object.__setattr__(self, name, v)
        object.__setattr__(self, "distance_m", d)

    def standard_density(self, x_m: np.ndarray) -> np.ndarray | None:
        """The density at ``x_m`` standardised over the profile (zero mean, unit variance;
        0 for a constant density); None without a density."""
        if self.density is None:
            return None
        rho = self.density
        std = float(np.std(rho))
        d = (rho - float(np.mean(rho))) / std if std > 0 else np.zeros_like(rho)
        return np.interp(np.asarray(x_m, dtype=float), self.distance_m, d)

    def at(self, name: str, x_m: np.ndarray) -> np.ndarray | None:
        """The measured ``name`` (``height_m`` or ``ground_return_share``) at ``x_m``, or None."""
        v = getattr(self, name)
        return None if v is None else np.interp(np.asarray(x_m, dtype=float), self.distance_m, v)


@dataclass(frozen=True, eq=False)
class CropLayer:
    """Crop over the ground along the path (see the module docstring); all lengths in m."""

    mean_height_m: float = 0.85
    height_std_m: float = 0.1
    correlation_m: float = 5.0
    ground_return_share: float = 0.2
    density_gain: float = 0.5
    min_ground_return_share: float = 0.02
    stubble_height_m: float = 0.15
    stubble_share: float = 0.1
    length_m: float = 1000.0
    dx_m: float = 0.1
    seed: int = 0
    #: measured crop along the path (:class:`CropProfile`): where given, it replaces the
    #: seeded height, ground share or density deviation
    profile: CropProfile | None = None
    _x: np.ndarray = field(init=False, repr=False)
    _d: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_number("mean_height_m", self.mean_height_m, low=0.0)
        check_number("height_std_m", self.height_std_m, low=0.0)
        check_number("correlation_m", self.correlation_m, low=0.0, strict=True)
        check_number("density_gain", self.density_gain, low=0.0)
        check_number("stubble_height_m", self.stubble_height_m, low=0.0)
        check_number("length_m", self.length_m, low=0.0, strict=True)
        check_number("dx_m", self.dx_m, low=0.0, strict=True)
        for name in ("ground_return_share", "min_ground_return_share", "stubble_share"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 1.0):
                raise ValueError(f"{name} = {value!r}: expected a share between 0 and 1")
        n = int(math.ceil(self.length_m / self.dx_m)) + 1
        a = math.exp(-self.dx_m / self.correlation_m)
        rng = np.random.default_rng(self.seed)
        w = rng.standard_normal(n)
        s = math.sqrt(1.0 - a * a)
        w[0] /= s  # start in the stationary distribution
        d = signal.lfilter([s], [1.0, -a], w)
        object.__setattr__(self, "_x", np.arange(n) * self.dx_m)
        object.__setattr__(self, "_d", d)

    def density(self, x_m: np.ndarray) -> np.ndarray:
        """Standardised crop density deviation at ``x_m`` (zero mean, unit variance): the
        profile's measured density standardised, else the seeded process."""
        if self.profile is not None:
            measured = self.profile.standard_density(x_m)
            if measured is not None:
                return measured
        return np.interp(np.asarray(x_m, dtype=float), self._x, self._d)

    def canopy_height_m(self, x_m: np.ndarray) -> np.ndarray:
        """Crop canopy height above the ground at ``x_m``, m (never below 0)."""
        measured = None if self.profile is None else self.profile.at("height_m", x_m)
        if measured is not None:
            return measured
        return np.maximum(self.mean_height_m + self.height_std_m * self.density(x_m), 0.0)

    def ground_share(self, x_m: np.ndarray) -> np.ndarray:
        """Probability that a return at ``x_m`` reaches the ground."""
        measured = None if self.profile is None else self.profile.at("ground_return_share", x_m)
        if measured is not None:
            return measured
        share = self.ground_return_share * (1.0 - self.density_gain * self.density(x_m))
        return np.clip(share, self.min_ground_return_share, 1.0)

    def surface_m(
        self, ground_m: np.ndarray, x_m: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """(surface hit m, ground flag) of one return per entry of ``x_m``: the ground, the
        stubble (uniformly up to ``stubble_height_m`` above it) or the canopy, drawn with
        the shares of the layer. ``ground_m`` is the true ground at ``x_m``."""
        x = np.asarray(x_m, dtype=float)
        g = np.asarray(ground_m, dtype=float)
        u = rng.random(x.shape)
        to_ground = u < self.ground_share(x)
        stubble = ~to_ground & (rng.random(x.shape) < self.stubble_share)
        canopy = self.canopy_height_m(x) * rng.uniform(0.9, 1.0, x.shape)  # the top leaves
        lift = np.where(
            to_ground,
            0.0,
            np.where(stubble, rng.uniform(0, self.stubble_height_m, x.shape), canopy),
        )
        return g + lift, to_ground
