"""The machine parameter set: Tables I and II of the paper as frozen, validated data.

Every field carries its SI unit and its source (a table, an equation, a section, or
"chosen" with the reason) in its metadata, so the parameter set documents itself:
``MachineParams.describe()`` lists them. Derived quantities are properties, never
stored copies.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["MachineParams", "PAPER_COMBINE", "field_info"]


def _field(
    default: float,
    unit: str,
    source: str,
    description: str,
    **bounds: float,
) -> Any:
    return Field(
        default,
        description=description,
        json_schema_extra={"unit": unit, "source": source},
        **bounds,
    )


_ANGLE = {"gt": -math.pi, "lt": math.pi}


class MachineParams(BaseModel):
    """A combine + header, in SI units. The defaults are the paper's combine.

    Construct with keyword arguments to change fields; the object is frozen, so use
    ``params.model_copy(update={...})`` (re-validated by :func:`hhc.params.replace`)
    for a variant.
    """

    model_config = ConfigDict(
        frozen=True, extra="forbid", strict=True, allow_inf_nan=False, validate_default=True
    )

    name: str = Field("paper combine", description="A label for reports.")

    # --- masses and inertias (Table I) -------------------------------------------------
    m_com_kg: float = _field(15000.0, "kg", "Table I", "combine body mass m_com", gt=0)
    m_h_kg: float = _field(5000.0, "kg", "Table I", "header mass m_h", gt=0)
    I_com_kg_m2: float = _field(
        66000.0, "kg m^2", "Table I", "body pitch inertia I_com about its centre of gravity", gt=0
    )
    I_h_kg_m2: float = _field(
        22000.0, "kg m^2", "Table I", "header inertia I_h about the pivot A", gt=0
    )
    h0_m: float = _field(1.2, "m", "Table I", "original height of the pivot A", gt=0)

    # --- tires (Table I; b_f, b_r are printed as "spring constant" but are dampers) ----
    k_f_N_m: float = _field(1303720.0, "N/m", "Table I", "front tire stiffness k_f", ge=0)
    k_r_N_m: float = _field(1673600.0, "N/m", "Table I", "rear tire stiffness k_r", ge=0)
    b_f_N_s_m: float = _field(
        22400.0, "N s/m", "Table I (printed as kg/s)", "front tire damping b_f", ge=0
    )
    b_r_N_s_m: float = _field(
        26300.0, "N s/m", "Table I (printed as kg/s)", "rear tire damping b_r", ge=0
    )
    a_m: float = _field(
        2.0, "m", "Table I", "front axle ahead of the body centre of gravity, a", gt=0
    )
    b_m: float = _field(
        1.3, "m", "Table I", "rear axle behind the body centre of gravity, b", gt=0
    )

    # --- structural angles and lengths (Table I, Figs. 3-4) ----------------------------
    zeta_h_rad: float = _field(0.3, "rad", "Table I", "structural angle zeta_h", **_ANGLE)
    zeta_cgh_rad: float = _field(0.1, "rad", "Table I", "structural angle zeta_cgh", **_ANGLE)
    phi_t1_rad: float = _field(0.3, "rad", "Table I", "structural angle phi_t1", **_ANGLE)
    phi_t2_rad: float = _field(0.5, "rad", "Table I", "structural angle phi_t2", **_ANGLE)
    l_t1_m: float = _field(2.9, "m", "Table I", "body CG to pivot A, l_t1", gt=0)
    l_t2_m: float = _field(3.0, "m", "Table I", "body CG to cylinder base, l_t2", gt=0)
    l_cgh_m: float = _field(2.0, "m", "Table I", "pivot A to header CG, l_cgh", gt=0)
    l_ins_m: float = _field(0.8, "m", "Table I", "cylinder mount side l_ins", gt=0)
    l_h_m: float = _field(4.6, "m", "Table I", "pivot A to header tip, l_h", gt=0)
    l_f_m: float = _field(1.7, "m", "Table I", "header-side linkage length l_f", gt=0)

    # --- electro-hydraulics (Eqs. 21-23, Section III-A) --------------------------------
    k_hydr_m_s_A: float = _field(
        0.032, "m/s/A", "Table I, Eq. (23)", "valve current to cylinder velocity k_hydr", gt=0
    )
    delay_s: float = _field(
        0.3, "s", "Section III-A", "hydraulic transport delay T of Eq. (23)", ge=0, le=10
    )
    valve_bandwidth_hz: float = _field(
        10.0,
        "Hz",
        "Section II-B",
        "valve natural frequency omega_v / 2 pi of Eq. (22) (the validated 10 Hz bandwidth)",
        gt=0,
    )
    valve_damping: float = _field(
        0.7,
        "1",
        "chosen: the paper gives only the bandwidth; 0.7 is a typical servo-valve value",
        "valve damping ratio zeta_v of Eq. (22)",
        gt=0,
        le=10,
    )
    g_m_s2: float = _field(9.81, "m/s^2", "standard gravity", "gravitational acceleration", gt=0)

    # --- derived quantities ------------------------------------------------------------
    @property
    def valve_omega_rad_s(self) -> float:
        """Valve natural frequency omega_v in rad/s (Eq. 22)."""
        return 2.0 * math.pi * self.valve_bandwidth_hz

    @property
    def total_mass_kg(self) -> float:
        """Body plus header mass, kg."""
        return self.m_com_kg + self.m_h_kg

    @property
    def wheelbase_m(self) -> float:
        """Front to rear axle distance a + b, m."""
        return self.a_m + self.b_m

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """One row per numeric field: key, default, unit, source, description, bounds."""
        rows = []
        for key, info in cls.model_fields.items():
            extra = info.json_schema_extra or {}
            if "unit" not in extra:
                continue
            rows.append(
                {
                    "key": key,
                    "default": info.default,
                    "unit": extra["unit"],
                    "source": extra["source"],
                    "description": info.description,
                    "expected": expected_range(key),
                }
            )
        return rows


def field_info(key: str) -> Any:
    """The pydantic ``FieldInfo`` of a machine parameter."""
    return MachineParams.model_fields[key]


def expected_range(key: str) -> str:
    """Human-readable expected range of a field, e.g. ``"a number > 0 kg"``."""
    info = MachineParams.model_fields.get(key)
    if info is None:
        return "one of the known keys"
    extra = info.json_schema_extra or {}
    unit = extra.get("unit")
    if unit is None:
        return "a string"
    parts = []
    for meta in info.metadata:
        for attr, symbol in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            value = getattr(meta, attr, None)
            if value is not None:
                parts.append(f"{symbol} {value:.6g}")
    bounds = " and ".join(parts)
    unit_text = "" if unit == "1" else f" {unit}"
    return f"a finite number {bounds}{unit_text}".rstrip() if bounds else f"a finite number in {unit}"


#: The default machine: the paper's combine, Tables I-II and Section III.
PAPER_COMBINE = MachineParams()
