"""The controller registry: every named design, its factory and its defaults, in one place.

The scenario schema (``controller.design``), the CLI (``--controllers`` choices and help),
:func:`hhc.controllers.design.design_controller` and the report read the designs from
:data:`DESIGNS`. This module imports nothing heavy, so the CLI can list the designs without
importing the controllers; a factory is imported when a design is made.

A factory is called as ``factory(plant, delay_s, preview=..., **defaults)``: ``plant`` the
python-control transfer function from cylinder velocity (m/s) to height (m), ``delay_s``
the transport delay, and the entry's ``defaults`` (each overridable per call) as keywords.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

__all__ = [
    "DesignEntry",
    "DESIGNS",
    "FEEDFORWARD_DEFAULTS",
    "design_entry",
    "design_names",
    "describe_designs",
]


@dataclass(frozen=True)
class DesignEntry:
    """One named design.

    ``summary`` is a template filled with ``defaults`` (e.g. ``"Ms <= {ms_max:g}"``);
    ``factory`` is ``"module:function"``; ``preview`` the kind of preview source the
    design uses (``"sensor"``, ``"map"`` or None).
    """

    name: str
    summary: str
    factory: str
    defaults: Mapping[str, Any] = field(default_factory=dict)
    preview: str | None = None

    def describe(self, **settings: Any) -> str:
        """The summary with the defaults (updated by ``settings``) filled in.

        Examples
        --------
        >>> from hhc.controllers.registry import design_entry
        >>> design_entry("pi-tuned").describe()
        'PI with the widest -3 dB sensitivity band under Ms <= 2, delay margin >= 0.1 s and -20 dB rejection at 0.01 Hz, the delay exact'
        """
        return self.summary.format(**{**self.defaults, **settings})

    def resolve(self) -> Callable[..., Any]:
        """The factory function (imported now)."""
        module, _, name = self.factory.partition(":")
        return getattr(importlib.import_module(module), name)


_D = "hhc.controllers.design"

#: The look-ahead feedforward's settings (the ``lookahead-*`` designs, through
#: :func:`hhc.controllers.lookahead.feedforward_command`): the plant inverse (``"full"``:
#: P(s)^-1 / (tau s + 1)^2, which cancels the linkage's lightly damped modes; ``"kinematic"``:
#: the linkage's gain alone) and its filter time constant tau, s (0.1 s: the filter passes
#: the ground up to 1.6 Hz and the plant's 1.8-2 Hz zeros ring little). The one home of
#: these defaults: :class:`~hhc.controllers.design.Design` and the scenario's
#: ``[controller.preview]`` read them from here.
FEEDFORWARD_DEFAULTS: Mapping[str, Any] = MappingProxyType({"inverse": "full", "filter_s": 0.1})

#: The designs by name, in the order the CLI and the report list them.
DESIGNS: dict[str, DesignEntry] = {
    e.name: e
    for e in (
        DesignEntry("pi-eq30", "the PI of Eq. (30)", f"{_D}:pi_eq30_design"),
        DesignEntry(
            "pi-tuned",
            "PI with the widest -3 dB sensitivity band under Ms <= {ms_max:g}, delay margin >= "
            "{delay_margin_min_s:g} s and {rejection_max_db:g} dB rejection at "
            "{rejection_frequency_hz:g} Hz, the delay exact",
            f"{_D}:pi_tuned_design",
            MappingProxyType(
                {
                    "ms_max": 2.0,
                    "delay_margin_min_s": 0.1,
                    "rejection_frequency_hz": 0.01,
                    "rejection_max_db": -20.0,
                }
            ),
        ),
        DesignEntry(
            "smith",
            "Smith predictor ({period_s:g} s) around a PI tuned for Ms <= {ms_max:g} on the "
            "exact Smith sensitivity",
            f"{_D}:smith_design",
            MappingProxyType({"ms_max": 2.0, "period_s": 0.01}),
        ),
        DesignEntry(
            "lqg",
            "sampled LQG ({period_s:g} s): Kalman filter on the plant, a terrain model and the "
            "commands in the delay pipe",
            f"{_D}:lqg_design",
            MappingProxyType({"period_s": 0.01}),
        ),
        DesignEntry(
            "skyhook",
            "PI on the height error plus damping on the header's absolute vertical velocity "
            "(an IMU), tuned like pi-tuned (Ms <= {ms_max:g})",
            f"{_D}:skyhook_design",
            MappingProxyType({"ms_max": 2.0, "period_s": 0.01}),
        ),
        DesignEntry(
            "lookahead-sensor",
            "PI of Eq. (30) plus feedforward from a forward terrain sensor",
            f"{_D}:lookahead_design",
            FEEDFORWARD_DEFAULTS,
            preview="sensor",
        ),
        DesignEntry(
            "lookahead-map",
            "PI of Eq. (30) plus feedforward from a terrain map through GNSS",
            f"{_D}:lookahead_design",
            FEEDFORWARD_DEFAULTS,
            preview="map",
        ),
        DesignEntry(
            "mpc-preview",
            "PI of Eq. (30) plus a preview MPC from a forward terrain sensor: the delay plus "
            "{preview_s:g} s in {step_s:g} s steps, within the cylinder's velocity limit "
            "(x {velocity_share:g}) and stroke, OSQP warm-started every {period_s:g} s "
            "(constrained = false: the LQ-preview variant)",
            f"{_D}:mpc_design",
            # chosen (hhc.controllers.mpc.MpcSettings says why)
            MappingProxyType(
                {
                    "period_s": 0.01,
                    "step_s": 0.05,
                    "preview_s": 1.0,
                    "rate_weight_s2": 1e-2,
                    "velocity_share": 0.97,
                    "constrained": True,
                }
            ),
            preview="sensor",
        ),
    )
}


def design_names() -> tuple[str, ...]:
    """The registered design names, in order.

    Examples
    --------
    >>> from hhc.controllers.registry import design_names
    >>> design_names()[:3]
    ('pi-eq30', 'pi-tuned', 'smith')
    """
    return tuple(DESIGNS)


def design_entry(name: str) -> DesignEntry:
    """The entry of ``name``; a ValueError names the known designs."""
    try:
        return DESIGNS[name]
    except KeyError:
        raise ValueError(f"controller = {name!r}: expected one of {', '.join(DESIGNS)}") from None


def describe_designs() -> list[tuple[str, str]]:
    """(name, description) of every design, its defaults filled in."""
    return [(name, entry.describe()) for name, entry in DESIGNS.items()]
