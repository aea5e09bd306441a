"""Numbers published in Xie, Alleyne, Greer and Deneault, "Fundamental Limits in
Combine Harvester Header Height Control" (the paper hhc implements).

This module is reference data, not parameters: it holds what the paper prints, each
value with the place it comes from. Models build on it (Eq. 20, Eqs. 17-19) and the
``hhc limits`` table shows it in its "paper" column. Where the OCR text was garbled, the
reading used is the one recorded in ``tests/reference/README.md``.
"""

from __future__ import annotations

from types import MappingProxyType

#: Eq. (20): high-frequency gain of P_com(s), m of height per m/s of cylinder velocity
#: times s (the gain in front of the factored form).
EQ20_GAIN = 3.5832
#: Eq. (20): zeros of P_com(s) in 1/s (the factors are (s + 1.48 +- 12.9i)(s + 1.05 +- 11.7i)).
EQ20_ZEROS = (-1.48 + 12.9j, -1.48 - 12.9j, -1.05 + 11.7j, -1.05 - 11.7j)
#: Eq. (20): poles of P_com(s) in 1/s, including the integrator of the velocity input.
EQ20_POLES = (0.0 + 0.0j, -1.35 + 12.9j, -1.35 - 12.9j, -0.61 + 8.87j, -0.61 - 8.87j)

#: Eqs. (17)-(19), read as in ``tests/reference/README.md``: the last term of each equation is the heave
#: rate dv/dt. Each row maps the regressors
#: (l_c, l_c'', beta, theta, v, theta', v') to the acceleration on the left-hand side.
EQ17_19_REGRESSORS = ("l_c", "l_c_ddot", "beta", "theta", "v", "theta_dot", "v_dot")
EQ17_BETA_DDOT = (0.0029421, -1.0995, 1.958, 97.014, -10.053, 1.5394, -0.21343)
EQ18_THETA_DDOT = (-0.0029421, -0.44167, -1.958, -97.014, 10.053, -1.5394, 0.21343)
EQ19_V_DDOT = (-0.10486, -0.1624, 16.36, 100.06, -141.32, 1.7672, -2.375)

#: Eq. (30): the PI gains "tuned to maximize bandwidth" with the 0.3 s delay.
#: kp in (m/s)/m, ki in (m/s)/(m s).
EQ30_KP, EQ30_KI = 0.1482, 0.018
#: Eq. (31): the PI gains used for cases 1 and 2 of Fig. 15 (no delay).
EQ31_KP, EQ31_KI = 0.1482, 1.0
#: Section IV-B / Fig. 10: the two proportional gains of the root locus, (m/s)/m.
FIG10_KP = (0.284, 150.0)
#: Section III-A: total hydraulic time delay T, s.
DELAY_S = 0.3
#: Section II-B: validated valve bandwidth, Hz.
VALVE_BANDWIDTH_HZ = 10.0

#: Section IV-B text: natural frequencies (Hz) and damping ratios of Eq. (20)'s non-trivial
#: poles and zeros, to the precision the paper prints them.
TEXT_POLES = ((2.1, 0.104), (1.4, 0.069))
TEXT_ZEROS = ((2.07, 0.114), (1.87, 0.0894))
#: Section IV-B: sensitivity with kp = 0.284 and no delay cannot reject disturbances above
#: "approximately 0.4 Hz" (read off Fig. 11).
TEXT_P_BANDWIDTH_HZ = 0.4
#: Section IV-C: bandwidth with the 0.3 s delay and the PI of Eq. (30).
TEXT_PI_DELAY_BANDWIDTH_HZ = 0.17

#: Table II: the equilibrium the paper linearized about. Angles in rad, lengths in m,
#: forces in N. The table is not self-consistent (see ``tests/reference/README.md``); it is kept as printed.
TABLE_II = MappingProxyType(
    {
        "alpha_rad": 0.113,
        "rho_rad": 0.5221,
        "gamma_rad": 1.0359,
        "phi_rad": -0.1002,
        "l_c_m": 1.3259,
        "beta_rad": 0.3866,
        "theta_rad": -0.0171,
        "v_m": -0.0941,
        "x_A_m": 2.5922,
        "z_A_m": -0.7321,
        "F_Ax_N": 157540.0,
        "F_Az_N": 446850.0,
        "F_l_N": 158330.0,
        "F_f_N": 94660.0,
        "F_r_N": 81900.0,
    }
)
