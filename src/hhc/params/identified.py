"""The ``[identified]`` section of a machine file: a plant given by test data.

``hhc identify`` writes it: the poles and zeros of s P(s) in the structure of Eq. (20)
(integrator, two lightly damped pole pairs, two zero pairs, the high-frequency gain), the
valve (k_hydr, dead band, Eq. 22 bandwidth and damping), the transport delay, each with its
95 % interval, the covariance of the plant parameters (for the limits' uncertainty), the
fit quality and the logs it came from. A machine with this section uses it as its plant
wherever a command would use Eq. (20).
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["IdentifiedMode", "IdentifiedPlant", "PLANT_PARAMETER_NAMES"]

#: Order of the plant parameter vector that ``covariance`` refers to.
PLANT_PARAMETER_NAMES = (
    "hf_gain",
    "pole1_hz",
    "pole1_zeta",
    "pole2_hz",
    "pole2_zeta",
    "zero1_hz",
    "zero1_zeta",
    "zero2_hz",
    "zero2_zeta",
)

_CFG = ConfigDict(frozen=True, extra="forbid", strict=True, allow_inf_nan=False)


def _interval() -> object:
    return Field(min_length=2, max_length=2, description="95 % interval [low, high]")


class IdentifiedMode(BaseModel):
    """A complex pole or zero pair: natural frequency (Hz) and damping ratio, with intervals."""

    model_config = _CFG
    wn_hz: float = Field(gt=0, description="natural frequency, Hz")
    zeta: float = Field(gt=-1, lt=2, description="damping ratio")
    wn_hz_interval: list[float] = _interval()  # type: ignore[assignment]
    zeta_interval: list[float] = _interval()  # type: ignore[assignment]


class IdentifiedPlant(BaseModel):
    """The identified machine: plant, valve and delay from the pulse and multisine tests."""

    model_config = _CFG
    poles: list[IdentifiedMode] = Field(min_length=1, description="pole pairs of s P(s)")
    zeros: list[IdentifiedMode] = Field(description="zero pairs of s P(s)")
    hf_gain: float = Field(description="high-frequency gain lim s P(s), m/m")
    hf_gain_interval: list[float] = _interval()  # type: ignore[assignment]
    delay_s: float = Field(ge=0, le=10, description="transport delay T, s")
    delay_s_interval: list[float] = _interval()  # type: ignore[assignment]
    effective_delay_s: float = Field(ge=0, description="T + 2 zeta_v / omega_v, s")
    effective_delay_s_interval: list[float] = _interval()  # type: ignore[assignment]
    valve_hz: float = Field(gt=0, description="valve bandwidth of Eq. (22), Hz")
    valve_zeta: float = Field(gt=0, description="valve damping of Eq. (22)")
    k_hydr: float = Field(gt=0, description="valve gain, m/s per command unit")
    k_hydr_interval: list[float] = _interval()  # type: ignore[assignment]
    deadband: float = Field(ge=0, description="valve dead band, command units")
    deadband_interval: list[float] = _interval()  # type: ignore[assignment]
    command_unit: str = Field(default="", description="the logger's valve command unit")
    latency_s: float = Field(default=0.0, ge=0, description="height reading latency (not plant), s")
    covariance: list[list[float]] = Field(
        default_factory=list,
        description="covariance of the plant parameters in PLANT_PARAMETER_NAMES order",
    )
    fit_nrmse: float = Field(ge=0, description="NRMSE of the height on held-back data")
    pulse_nrmse: float = Field(ge=0, description="NRMSE of the stroke on held-back pulses")
    pulse_log: str = Field(description="the pulse test log")
    closed_loop_log: str = Field(description="the closed-loop multisine log")
    period_s: float = Field(gt=0, description="multisine period, s")
    warnings: list[str] = Field(default_factory=list)

    @model_validator(mode="after")
    def _check(self) -> IdentifiedPlant:
        n = len(PLANT_PARAMETER_NAMES)
        if self.covariance and (
            len(self.covariance) != n or any(len(r) != n for r in self.covariance)
        ):
            raise ValueError(f"covariance must be {n} x {n} ({', '.join(PLANT_PARAMETER_NAMES)})")
        if len(self.poles) != 2 or len(self.zeros) != 2:
            if self.covariance:
                raise ValueError("covariance is defined for two pole and two zero pairs")
        for row in self.covariance:
            if not all(math.isfinite(x) for x in row):
                raise ValueError("covariance entries must be finite")
        return self

    def parameter_vector(self) -> list[float]:
        """The plant parameters in :data:`PLANT_PARAMETER_NAMES` order (slowest pair first)."""
        p = sorted(self.poles, key=lambda m: m.wn_hz)
        z = sorted(self.zeros, key=lambda m: m.wn_hz)
        return [
            self.hf_gain,
            p[0].wn_hz,
            p[0].zeta,
            p[1].wn_hz,
            p[1].zeta,
            z[0].wn_hz,
            z[0].zeta,
            z[1].wn_hz,
            z[1].zeta,
        ]
