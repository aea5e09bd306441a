"""The plant factory: one way to get the plant, cylinder velocity (m/s) -> header height (m).

:func:`make_plant` returns a :class:`PlantModel`: the plant as a python-control
``TransferFunction`` (``.tf``), which plant it is (``.kind``, ``.label``) and the machine and
operating point it was made for. Every command and study asks this factory; the packing of
a plant for the simulation kernel is an adapter in :mod:`hhc.sim.plant`
(:func:`hhc.sim.plant.for_simulation`).

Kinds (:data:`PLANT_KINDS`):

- ``published``: Eq. (20) as printed (optionally with the zero-damping what-if);
- ``linearized``: Eqs. (17)-(19), reduced to its minimal transfer function;
- ``nonlinear``: the nonlinear model of Eqs. (1)-(16) linearized at the operating point;
- ``testbed``: the hydraulic test bed of Fig. 5, G/s;
- ``auto``: follows the machine. ``published`` for the paper combine's mechanics, and
  ``nonlinear`` when the machine changes a mechanical parameter (anything but the
  actuator's ``delay_s``, ``valve_*`` and ``k_hydr_m_s_A``, which act outside the plant).

A plant that ignores machine keys the machine changes says so: :attr:`PlantModel.ignored_keys`
names them and :func:`make_plant` issues a :class:`PlantWarning`.

New kinds (e.g. a plant identified from field data) register with
:func:`register_plant_kind`: a builder ``(machine, height_m, options) -> TransferFunction``
and the machine keys the plant depends on.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import control

from hhc.errors import InputError, PlantWarning
from hhc.params.machine import MachineParams

__all__ = [
    "ACTUATOR_KEYS",
    "PLANT_KINDS",
    "PlantKind",
    "PlantModel",
    "PlantWarning",
    "changed_keys",
    "make_plant",
    "register_plant_kind",
    "resolve_kind",
]

#: Machine keys of the actuator path (delay, valve, flow gain): they act outside the plant.
ACTUATOR_KEYS = frozenset({"delay_s", "valve_bandwidth_hz", "valve_damping", "k_hydr_m_s_A"})
#: Machine keys that are labels, not physics.
_LABEL_KEYS = frozenset({"name", "description"})

Builder = Callable[[MachineParams, float, Mapping[str, Any]], control.TransferFunction]


@dataclass(frozen=True)
class PlantKind:
    """One kind of plant the factory can make.

    ``label`` may name ``{height_m}`` (the operating point);
    ``uses``: the machine keys the plant depends on (``None``: every mechanical key);
    ``options``: the keyword options the builder accepts (e.g. ``zero_damping``).
    """

    name: str
    label: str
    build: Builder
    uses: frozenset[str] | None = None
    options: frozenset[str] = frozenset()


def _published(machine: MachineParams, height_m: float, options: Mapping[str, Any]):
    from hhc.models.published import published_plant

    return published_plant(options.get("zero_damping"))


def _minimal(ss: control.StateSpace) -> control.TransferFunction:
    return control.tf(
        control.minreal(control.tf(ss), tol=1e-6, verbose=False), inputs="l_c_dot", outputs="h"
    )


def _linearized(machine: MachineParams, height_m: float, options: Mapping[str, Any]):
    from hhc.models.linearized import linearized_plant

    return _minimal(linearized_plant(machine))


def _nonlinear(machine: MachineParams, height_m: float, options: Mapping[str, Any]):
    from hhc.analysis.linearize import nonlinear_plant

    return _minimal(nonlinear_plant(machine, height_m))


def _testbed(machine: MachineParams, height_m: float, options: Mapping[str, Any]):
    from hhc.models.testbed import testbed_plant

    return testbed_plant()


#: The registered plant kinds, by name (``auto`` is resolved before, see :func:`resolve_kind`).
PLANT_KINDS: dict[str, PlantKind] = {}


def register_plant_kind(kind: PlantKind) -> None:
    """Add (or replace) a plant kind: the hook for plants from other sources.

    Examples
    --------
    >>> import control
    >>> from hhc.models.plants import PlantKind, make_plant, register_plant_kind, PLANT_KINDS
    >>> register_plant_kind(PlantKind("first-order", "1 / (s (s + 1))",
    ...     lambda machine, height_m, options: control.tf([1.0], [1.0, 1.0, 0.0]), frozenset()))
    >>> make_plant("first-order").tf.poles().size
    2
    >>> del PLANT_KINDS["first-order"]
    """
    PLANT_KINDS[kind.name] = kind


register_plant_kind(
    PlantKind(
        "published",
        "published Eq. (20)",
        _published,
        uses=frozenset(),
        options=frozenset({"zero_damping"}),
    )
)
register_plant_kind(
    PlantKind(
        "linearized",
        "linearized Eqs. (17)-(19)",
        _linearized,
        # the printed coefficients of Eqs. (17)-(19); the machine sets only the output geometry
        uses=frozenset({"l_t1_m", "phi_t1_rad", "l_h_m", "zeta_h_rad"}),
    )
)
register_plant_kind(
    PlantKind(
        "nonlinear",
        "nonlinear Eqs. (1)-(16) at h = {height_m:g} m (linearized there for the analysis)",
        _nonlinear,
    )
)
register_plant_kind(PlantKind("testbed", "test bed (Fig. 5)", _testbed, uses=frozenset()))


def _identified(machine: MachineParams, height_m: float, options: Mapping[str, Any]):
    from hhc.models.identified import identified_plant

    if machine.identified is None:
        raise InputError(
            f"plant = 'identified' with machine {machine.name!r}: expected a machine file with "
            "an [identified] section (written by `hhc identify`)"
        )
    return identified_plant(machine.identified)


register_plant_kind(
    PlantKind(
        "identified",
        "identified from test logs (hhc identify)",
        _identified,
        uses=frozenset(),
    )
)


def changed_keys(machine: MachineParams) -> tuple[str, ...]:
    """The mechanical keys of ``machine`` that differ from the paper combine's.

    Examples
    --------
    >>> from hhc.params import MachineParams
    >>> changed_keys(MachineParams(m_h_kg=4500.0, delay_s=0.1))
    ('m_h_kg',)
    """
    default = MachineParams()
    return tuple(
        key
        for key in type(machine).model_fields
        if key not in ACTUATOR_KEYS
        and key not in _LABEL_KEYS
        and key != "identified"
        and getattr(machine, key) != getattr(default, key)
    )


def resolve_kind(kind: str, machine: MachineParams) -> str:
    """``auto`` -> ``published`` for the paper combine's mechanics, else ``nonlinear``."""
    if machine.identified is not None and kind in ("auto", "published", "linearized", "nonlinear"):
        # a machine identified from its logs (hhc identify): its physical parameters are not
        # known, its measured plant takes the place of every model of the combine
        return "identified"
    if kind == "auto":
        return "nonlinear" if changed_keys(machine) else "published"
    if kind not in PLANT_KINDS:
        raise InputError(f"plant = {kind!r}: expected one of {', '.join(['auto', *PLANT_KINDS])}")
    return kind


@dataclass(frozen=True, eq=False)
class PlantModel:
    """A plant from the factory: cylinder velocity ``l_c_dot`` (m/s) -> height ``h`` (m).

    ``tf`` is computed on first use (a linearization of the nonlinear model takes a while).

    Examples
    --------
    >>> import hhc
    >>> p = hhc.make_plant("testbed")
    >>> p.label, p.tf.poles()
    ('test bed (Fig. 5)', array([0.+0.j]))
    """

    kind: str
    machine: MachineParams
    height_m: float
    options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """Which plant this is, for people (e.g. ``published Eq. (20)``)."""
        label = PLANT_KINDS[self.kind].label.format(height_m=self.height_m)
        zd = self.options.get("zero_damping")
        return label if zd is None else f"{label}, zeros at damping {zd:g}"

    @cached_property
    def tf(self) -> control.TransferFunction:
        """The plant as a python-control transfer function."""
        return PLANT_KINDS[self.kind].build(self.machine, self.height_m, self.options)

    @property
    def ignored_keys(self) -> tuple[str, ...]:
        """Mechanical keys the machine changes that this plant does not depend on."""
        uses = PLANT_KINDS[self.kind].uses
        if uses is None:
            return ()
        return tuple(k for k in changed_keys(self.machine) if k not in uses)

    def describe(self) -> dict[str, Any]:
        """JSON-ready: ``kind``, ``label``, ``height_m`` and ``ignored_machine_keys``."""
        return {
            "kind": self.kind,
            "label": self.label,
            "height_m": self.height_m,
            "ignored_machine_keys": list(self.ignored_keys),
        }


def make_plant(
    kind: str = "auto",
    machine: MachineParams | None = None,
    height_m: float | None = None,
    *,
    warn: bool = True,
    **options: Any,
) -> PlantModel:
    """The plant of ``kind`` for ``machine`` at header height ``height_m``.

    Parameters
    ----------
    kind : str
        ``auto`` (default: follows the machine), ``published``, ``linearized``,
        ``nonlinear``, ``testbed`` or a kind added with :func:`register_plant_kind`.
    machine : MachineParams, optional
        The machine (default: the paper combine).
    height_m : float, optional
        Operating point, header tip height above ground in m (default ``machine.h_set_m``).
    warn : bool
        Issue a :class:`PlantWarning` naming the machine keys the plant ignores.
    **options
        Options of the kind, e.g. ``zero_damping`` for ``published``.

    Returns
    -------
    PlantModel
        ``.tf`` is the python-control transfer function; ``.kind`` and ``.label`` say
        which plant was used.

    Examples
    --------
    >>> from hhc.models.plants import make_plant
    >>> p = make_plant()
    >>> p.kind, p.label
    ('published', 'published Eq. (20)')
    >>> round(float(p.tf.num[0][0][0]), 4)
    3.5832
    """
    machine = machine or MachineParams()
    kind = resolve_kind(kind, machine)
    spec = PLANT_KINDS[kind]
    options = {k: v for k, v in options.items() if v is not None}
    unknown = sorted(set(options) - spec.options)
    if unknown:
        raise InputError(
            f"plant {kind!r}: option {unknown[0]!r} not known; expected one of "
            f"{sorted(spec.options) or 'none'}"
        )
    options = {k: v for k, v in options.items() if v is not None}
    model = PlantModel(
        kind, machine, machine.h_set_m if height_m is None else float(height_m), options
    )
    if warn and model.ignored_keys:
        warnings.warn(
            f"plant {kind!r} ({model.label}) ignores the machine's "
            f"{', '.join(model.ignored_keys)}: the plant is "
            f"{'as printed' if spec.uses == frozenset() else 'not built from them'}",
            PlantWarning,
            stacklevel=2,
        )
    return model
