"""Ground profiles z(x) along the travel distance x (m) for the tests of Section V.

The paper's header tracking test (Section V, Figs. 13-15) drives past trapezoidal test
blocks; their geometry is not given in the text, so :class:`TrapezoidBlocks` takes it as
parameters. Steps, ramps, sines and swept sines are the usual identification inputs
(Fig. 9's sine sweep is a height reference; here the same shapes are available as ground).
Random roughness (ISO 8608) is in :mod:`hhc.terrain.iso8608`, measured profiles in
:mod:`hhc.terrain.measured`.

Every profile is a frozen :class:`Terrain` with a vectorized ``elevation_m(x)``; it is zero
before its first feature (a level run-in), so positions behind the start (the tires at
t = 0) are well defined.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hhc.errors import InputError, check_number
from hhc.terrain.crop import CropProfile

__all__ = [
    "Terrain",
    "Flat",
    "Step",
    "Ramp",
    "Sine",
    "SweptSine",
    "TrapezoidBlocks",
    "SampledTerrain",
]


class Terrain:
    """A ground profile: elevation (m) as a function of the travel distance x (m)."""

    def elevation_m(self, x_m: np.ndarray | float) -> np.ndarray:
        """Ground elevation at ``x_m`` (array or scalar, m), same shape, m."""
        raise NotImplementedError

    def __call__(self, x_m: np.ndarray | float) -> np.ndarray:
        return self.elevation_m(x_m)


@dataclass(frozen=True)
class Flat(Terrain):
    """Level ground at ``level_m`` (the concrete of the block test)."""

    level_m: float = 0.0

    def __post_init__(self) -> None:
        check_number("level_m", self.level_m)

    def elevation_m(self, x_m):
        return np.full(np.shape(x_m), float(self.level_m))


@dataclass(frozen=True)
class Step(Terrain):
    """A step of ``height_m`` at ``at_m``."""

    height_m: float
    at_m: float = 0.0

    def __post_init__(self) -> None:
        check_number("height_m", self.height_m)
        check_number("at_m", self.at_m)

    def elevation_m(self, x_m):
        x = np.asarray(x_m, dtype=float)
        return np.where(x >= self.at_m, float(self.height_m), 0.0)


@dataclass(frozen=True)
class Ramp(Terrain):
    """A ramp rising by ``height_m`` between ``start_m`` and ``start_m + length_m``, then level."""

    height_m: float
    length_m: float
    start_m: float = 0.0

    def __post_init__(self) -> None:
        check_number("height_m", self.height_m)
        check_number("length_m", self.length_m, low=0.0, strict=True)
        check_number("start_m", self.start_m)

    def elevation_m(self, x_m):
        x = np.asarray(x_m, dtype=float)
        return self.height_m * np.clip((x - self.start_m) / self.length_m, 0.0, 1.0)


@dataclass(frozen=True)
class Sine(Terrain):
    """amplitude sin(2 pi (x - start) / wavelength) for x >= start_m, 0 before."""

    amplitude_m: float
    wavelength_m: float
    start_m: float = 0.0

    def __post_init__(self) -> None:
        check_number("amplitude_m", self.amplitude_m)
        check_number("wavelength_m", self.wavelength_m, low=0.0, strict=True)
        check_number("start_m", self.start_m)

    def elevation_m(self, x_m):
        x = np.asarray(x_m, dtype=float) - self.start_m
        return np.where(x >= 0, self.amplitude_m * np.sin(2 * np.pi * x / self.wavelength_m), 0.0)


@dataclass(frozen=True)
class SweptSine(Terrain):
    """A linear spatial chirp: wavenumber from ``start_cycles_m`` to ``end_cycles_m`` over ``length_m``.

    At ground speed v the temporal frequency is v times the wavenumber (cycles/m -> Hz).
    Zero before ``start_m`` and after the sweep.
    """

    amplitude_m: float
    start_cycles_m: float
    end_cycles_m: float
    length_m: float
    start_m: float = 0.0

    def __post_init__(self) -> None:
        check_number("amplitude_m", self.amplitude_m)
        check_number("start_cycles_m", self.start_cycles_m, low=0.0, strict=True)
        check_number("end_cycles_m", self.end_cycles_m, low=0.0, strict=True)
        check_number("length_m", self.length_m, low=0.0, strict=True)
        check_number("start_m", self.start_m)

    def elevation_m(self, x_m):
        s = np.asarray(x_m, dtype=float) - self.start_m
        rate = (self.end_cycles_m - self.start_cycles_m) / self.length_m
        phase = 2 * np.pi * (self.start_cycles_m * s + 0.5 * rate * s * s)
        return np.where((s >= 0) & (s <= self.length_m), self.amplitude_m * np.sin(phase), 0.0)


@dataclass(frozen=True)
class TrapezoidBlocks(Terrain):
    """``count`` trapezoidal blocks (Section V, Fig. 13): ramp up, top, ramp down.

    Attributes
    ----------
    height_m : float
        Block height.
    ramp_length_m : float
        Horizontal length of each ramp.
    top_length_m : float
        Length of the flat top.
    spacing_m : float
        Start-to-start distance of consecutive blocks (>= the block length).
    count : int
        Number of blocks.
    start_m : float
        Where the first block's ramp starts.
    """

    height_m: float = 0.2
    ramp_length_m: float = 1.0
    top_length_m: float = 2.0
    spacing_m: float = 10.0
    count: int = 3
    start_m: float = 5.0

    def __post_init__(self) -> None:
        check_number("height_m", self.height_m)
        check_number("ramp_length_m", self.ramp_length_m, low=0.0, strict=True)
        check_number("top_length_m", self.top_length_m, low=0.0)
        check_number("spacing_m", self.spacing_m, low=0.0, strict=True)
        check_number("start_m", self.start_m)
        if not isinstance(self.count, int) or isinstance(self.count, bool) or self.count < 1:
            raise InputError(f"count = {self.count!r}: expected an integer >= 1")
        if self.spacing_m < self.block_length_m:
            raise InputError(
                f"spacing_m = {self.spacing_m!r}: expected >= the block length "
                f"2 ramp_length_m + top_length_m = {self.block_length_m:g} m"
            )

    @property
    def block_length_m(self) -> float:
        """Length of one block, m."""
        return 2 * self.ramp_length_m + self.top_length_m

    @property
    def end_m(self) -> float:
        """Where the last block ends, m."""
        return self.start_m + (self.count - 1) * self.spacing_m + self.block_length_m

    def elevation_m(self, x_m):
        x = np.asarray(x_m, dtype=float) - self.start_m
        index = np.floor(x / self.spacing_m)
        s = x - index * self.spacing_m
        r, top = self.ramp_length_m, self.top_length_m
        shape = np.clip(np.minimum(s / r, (2 * r + top - s) / r), 0.0, 1.0)
        inside = (index >= 0) & (index < self.count)
        return np.where(inside, self.height_m * shape, 0.0)


@dataclass(frozen=True, eq=False)
class SampledTerrain(Terrain):
    """A profile given at points (measured or generated), linearly interpolated.

    Outside the sampled range the first / last elevation is held.

    Attributes
    ----------
    distance_m : numpy.ndarray
        Strictly increasing distances, m.
    elevations_m : numpy.ndarray
        Elevations at those distances, m.
    name : str
        Where the profile comes from.
    crop : CropProfile or None
        The crop measured over it (a terrain CSV's crop columns), None: none.
    """

    distance_m: np.ndarray
    elevations_m: np.ndarray
    name: str = "sampled"
    crop: CropProfile | None = None

    def __post_init__(self) -> None:
        d = np.array(self.distance_m, dtype=float)
        z = np.array(self.elevations_m, dtype=float)
        if d.ndim != 1 or d.shape != z.shape or d.size < 2:
            raise InputError(
                f"{self.name}: distance and elevation have shapes {d.shape} and {z.shape}; "
                "expected two 1-D arrays of the same length >= 2"
            )
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(z))):
            raise InputError(
                f"{self.name}: distance or elevation has non-finite values; expected finite numbers"
            )
        bad = np.nonzero(np.diff(d) <= 0)[0]
        if bad.size:
            i = int(bad[0]) + 1
            raise InputError(
                f"{self.name}: distance_m[{i}] = {d[i]!r} after {d[i - 1]!r}: expected strictly increasing distance"
            )
        d.setflags(write=False)
        z.setflags(write=False)
        object.__setattr__(self, "distance_m", d)
        object.__setattr__(self, "elevations_m", z)

    def elevation_m(self, x_m):
        return np.interp(np.asarray(x_m, dtype=float), self.distance_m, self.elevations_m)
