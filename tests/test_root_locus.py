"""Fig. 10: the root locus under P control cannot move poles far from the zeros."""

import numpy as np

from hhc.analysis.root_locus import root_locus
from hhc.models import published_plant
from tests.reference import paper_values as ref


def _close(poles, target, tol):
    return np.min(np.abs(np.asarray(poles) - target)) < tol


def test_marked_gains():
    rl = root_locus(published_plant(), (0.284, 150.0))
    low, high = rl.marked_poles
    # tests/reference/README.md, to their printed precision (0.01 abs; -536 to 1 abs)
    for target in ref.P_CLOSED_LOOP_POLES:
        assert _close(low, target, 0.01)
    for target in ref.P150_CLOSED_LOOP_POLES:
        assert _close(high, target, 1.0 if abs(target) > 100 else 0.01)


def test_high_gain_poles_end_at_the_zeros():
    rl = root_locus(published_plant(), (1e5,))
    zeros = published_plant().zeros()
    (poles,) = rl.marked_poles
    for z in zeros:
        assert _close(poles, z, 0.01)


def test_p_control_unstable_band():
    # the 1.4 Hz pair crosses into the RHP: unstable between two gains, both
    # checked by the closed-loop poles just inside and outside the interval
    import control

    p = published_plant()
    ((lo, hi),) = root_locus(p).unstable_gain_intervals
    assert 0.284 < lo < hi < 150.0  # the paper's two gains straddle the band
    for k, unstable in (
        (lo * 0.99, False),
        (lo * 1.01, True),
        (hi * 0.99, True),
        (hi * 1.01, False),
    ):
        poles = control.feedback(k * p, 1).poles()
        assert (poles.real.max() > 0) == unstable
