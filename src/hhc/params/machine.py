"""The machine parameter set: Tables I and II of the paper as frozen, validated data.

Every field carries its SI unit and its source (a table, an equation, a section, or
"chosen" with the reason) in its metadata, so the parameter set documents itself:
``MachineParams.describe()`` lists them. Derived quantities are properties, never
stored copies.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from hhc.params.identified import IdentifiedPlant

__all__ = ["MachineParams", "PAPER_COMBINE", "field_info"]


def _field(
    default: float,
    unit: str,
    source: str,
    description: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> Any:
    return Field(
        default=default,
        description=description,
        json_schema_extra={"unit": unit, "source": source},
        gt=gt,
        ge=ge,
        lt=lt,
        le=le,
    )


_ANGLE = {"gt": -math.pi, "lt": math.pi}


class MachineParams(BaseModel):
    """A combine + header, in SI units. The defaults are the paper's combine.

    Construct with keyword arguments to change fields; the object is frozen, so use
    ``params.model_copy(update={...})`` (re-validated by :func:`hhc.params.replace`)
    for a variant.

    Examples
    --------
    >>> import hhc
    >>> m = hhc.MachineParams(delay_s=0.1)
    >>> m.delay_s, m.m_h_kg
    (0.1, 5000.0)
    """

    model_config = ConfigDict(
        frozen=True, extra="forbid", strict=True, allow_inf_nan=False, validate_default=True
    )

    name: str = Field(default="paper combine", description="A label for reports.")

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
    # a tire without stiffness carries no load: the body would fall through the ground
    k_f_N_m: float = _field(1303720.0, "N/m", "Table I", "front tire stiffness k_f", gt=0)
    k_r_N_m: float = _field(1673600.0, "N/m", "Table I", "rear tire stiffness k_r", gt=0)
    b_f_N_s_m: float = _field(
        22400.0, "N s/m", "Table I (printed as kg/s)", "front tire damping b_f", ge=0
    )
    b_r_N_s_m: float = _field(
        26300.0, "N s/m", "Table I (printed as kg/s)", "rear tire damping b_r", ge=0
    )
    a_m: float = _field(
        2.9,
        "m",
        "calibrated: the one table change that lets the nonlinear model's poles match "
        "Eq. (20) with Table I's masses, inertias and tires (tests/reference/README.md; "
        "hhc.analysis.calibration.FIXED_CHANGES), Table I printed 2.0",
        "front axle ahead of the body centre of gravity, a",
        gt=0,
    )
    b_m: float = _field(1.3, "m", "Table I", "rear axle behind the body centre of gravity, b", gt=0)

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

    # --- geometry the text leaves open (nonlinear model, Eqs. 1-9) ----------------------
    gamma_0_rad: float = _field(
        1.519356,
        "rad",
        "calibrated: hhc.analysis.calibration.calibrate() fits the linearization to Eq. (20); "
        "Table II printed gamma + beta + theta = 1.4054",
        "cylinder triangle angle gamma at beta + theta = 0: Eqs. (3) and (10) give "
        "gamma = gamma_0 - beta - theta, gamma_0 = pi - zeta_c - alpha_0",
        gt=0,
        lt=2 * math.pi,
    )
    tip_offset_m: float = _field(
        0.0,
        "m",
        "chosen: the tip is the l_h point of Table I (Eq. 9 read as h = z_A - l_h sin(beta + "
        "zeta_h)); hhc.analysis.calibration keeps it fixed (the Eq. 20 fit is nearly flat in it)",
        "header tip (height sensor) offset from the l_h point, perpendicular to the l_h line "
        "in the header frame, positive downward",
        ge=-5,
        le=5,
    )
    l_c_min_m: float = _field(
        1.839,
        "m",
        "chosen: not in the text; header heights about -0.3 m to 1.5 m over the stroke",
        "shortest cylinder length (stroke limit)",
        gt=0,
    )
    l_c_max_m: float = _field(
        2.108,
        "m",
        "chosen: not in the text; header heights about -0.3 m to 1.5 m over the stroke",
        "longest cylinder length (stroke limit)",
        gt=0,
    )
    h_set_m: float = _field(
        0.2,
        "m",
        "chosen: tip about 0.2 m above ground at the operating point (tests/reference/README.md); "
        "Table II does not close",
        "header height set point of the default operating point",
        gt=-5,
        lt=10,
    )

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

    # --- a plant given by test data (``hhc identify``) ---------------------------------
    identified: IdentifiedPlant | None = Field(
        default=None,
        description="the plant, valve and delay identified from test logs (hhc identify); "
        "when present it is the machine's plant in place of Eq. (20)",
    )

    @model_validator(mode="after")
    def _check_geometry(self) -> MachineParams:
        lo, hi = abs(self.l_ins_m - self.l_f_m), self.l_ins_m + self.l_f_m
        if not lo < self.l_c_min_m < self.l_c_max_m < hi:
            raise ValueError(
                f"need |l_ins - l_f| = {lo:.6g} < l_c_min_m = {self.l_c_min_m:.6g} < "
                f"l_c_max_m = {self.l_c_max_m:.6g} < l_ins + l_f = {hi:.6g} m (the cylinder "
                "triangle must close over the stroke); set the stroke limits inside that range"
            )
        parallel = self.m_h_kg * self.l_cgh_m**2
        if self.I_h_kg_m2 <= parallel:
            # scaling the inertia with the mass keeps the header's radius of gyration
            fields = type(self).model_fields
            i_ref, m_ref = fields["I_h_kg_m2"].default, fields["m_h_kg"].default
            scaled = i_ref * self.m_h_kg / m_ref
            hint = (
                f": the paper's header has I_h_kg_m2 = {i_ref:.6g} at m_h_kg = {m_ref:.6g}, "
                f"so I_h_kg_m2 = {scaled:.6g} at this mass"
                if scaled > parallel
                else ""
            )
            raise ValueError(
                f"I_h_kg_m2 = {self.I_h_kg_m2:.6g} must exceed m_h_kg * l_cgh_m^2 = "
                f"{self.m_h_kg:.6g} * {self.l_cgh_m:.6g}^2 = {parallel:.6g} kg m^2 (the inertia "
                "about the pivot A includes its parallel-axis part); scale I_h_kg_m2 with the "
                f"mass{hint}"
            )
        return self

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
    def body_cg_height_m(self) -> float:
        """Body CG height above flat ground with unloaded tires and theta = 0, m.

        The pivot A is then at the height h0 (Table I), so this is h0 + l_t1 sin(phi_t1).
        """
        return self.h0_m + self.l_t1_m * math.sin(self.phi_t1_rad)

    @property
    def cylinder_base_angle_rad(self) -> float:
        """Direction (counter-clockwise from x, body frame) from A to the cylinder base, rad.

        Table I places the base at l_t2, phi_t2 from the body CG, but that point is not
        l_ins from A. The model keeps l_ins and takes only the direction from A towards
        the (l_t2, phi_t2) point. It sets the reported force directions, not the dynamics.
        """
        dx = self.l_t2_m * math.cos(self.phi_t2_rad) - self.l_t1_m * math.cos(self.phi_t1_rad)
        dz = -self.l_t2_m * math.sin(self.phi_t2_rad) + self.l_t1_m * math.sin(self.phi_t1_rad)
        return math.atan2(dz, dx)

    @property
    def wheelbase_m(self) -> float:
        """Front to rear axle distance a + b, m."""
        return self.a_m + self.b_m

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """One row per numeric field: key, default, unit, source, description, bounds."""
        rows = []
        for key, info in cls.model_fields.items():
            extra = info.json_schema_extra
            if not isinstance(extra, dict) or "unit" not in extra:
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
    extra = info.json_schema_extra
    unit = extra.get("unit") if isinstance(extra, dict) else None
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
    return (
        f"a finite number {bounds}{unit_text}".rstrip() if bounds else f"a finite number in {unit}"
    )


#: The default machine: the paper's combine, Tables I-II and Section III.
PAPER_COMBINE = MachineParams()
