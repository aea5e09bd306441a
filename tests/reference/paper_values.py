"""Published values the tests check against, each with its source.

These are typed in from the paper text and the checked reading of it in
``README.md`` beside this file; they are deliberately not imported from ``hhc.paper``
so that a typo in one place is caught by the other.
"""

# Section IV-B and Eq. (20): natural frequencies (Hz) and damping of poles and zeros.
EQ20_POLES_HZ = (2.06, 1.42)  # Eq. (20): |-1.35+12.9i|/2pi = 2.064, |-0.61+8.87i|/2pi = 1.415
EQ20_POLE_ZETA = (0.104, 0.069)  # Section IV-B text
EQ20_ZEROS_HZ = (2.07, 1.87)  # Section IV-B text
EQ20_ZERO_ZETA = (0.114, 0.0894)  # Section IV-B text
EQ20_HF_GAIN = 3.5832  # Eq. (20)

# Section IV-C: bandwidth with the 0.3 s delay and the PI of Eq. (30).
PI_EQ30_DELAY_BANDWIDTH_HZ = 0.17

# README.md, Eqs. (17)-(19) reading: eigenvalues of the 6x6 mechanical state matrix.
EQ17_19_EIGS = (-1.349 + 12.388j, -0.608 + 8.984j)
# README.md: linearized output map dh = dv + 2.755 dtheta - 3.558 dbeta.
OUTPUT_DTHETA = 2.755
OUTPUT_DBETA = -3.558

# README.md, Section IV: P control kp = 0.284, no delay.
P_BANDWIDTH_3DB_HZ = 0.29
P_BANDWIDTH_0DB_HZ = 1.24
P_MS = 2.46
P_CLOSED_LOOP_POLES = (-1.35 + 12.90j, -0.245 + 8.97j, -1.75)
# kp = 150: closed-loop poles next to the open-loop zeros (Fig. 10).
P150_CLOSED_LOOP_POLES = (-536.0, -1.48 + 12.91j, -1.00 + 11.71j)

# README.md: PI of Eq. (30) with exact 0.3 s delay.
PI_EQ30_GAIN_MARGIN = 4.55
PI_EQ30_PHASE_MARGIN_DEG = 66.5
PI_EQ30_CROSSOVER_HZ = 0.150
PI_EQ30_MS = 1.32
PI_EQ30_MS_FREQ_HZ = 0.54
PI_EQ30_BANDWIDTH_3DB_HZ = 0.105
# README.md: PI of Eq. (31) with the delay: closed-loop pole at +0.53, PM -24 deg.
PI_EQ31_DELAY_RIGHTMOST_RE = 0.53
PI_EQ31_DELAY_PHASE_MARGIN_DEG = -24.0
