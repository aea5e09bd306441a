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


def test_batched_roots_equal_python_control():
    # Fig. 10's loci and the stability scan's rightmost pole equal python-control's
    # root_locus_map to the last bit (same companion matrices, same LAPACK routine, same
    # branch following), on Eq. (20), the linearized model, a plant with a zero at the
    # origin, one with a double pole there, and a biproper one whose degree drops at k = 1
    import control

    from hhc.analysis.limits import plant_tf
    from hhc.analysis.root_locus import rightmost_real_parts

    gains = np.unique(np.concatenate([[0.0, 1.0], np.geomspace(1e-4, 1e5, 400)]))
    for plant in (
        plant_tf("published"),
        plant_tf("linearized"),
        control.tf([1, 0], [1, 3, 2, 0]),
        control.tf([1, 1], [1, 3, 0, 0]),
        control.tf([-1.0, 1.0], [1.0, 2.0]),
    ):
        theirs = np.asarray(control.root_locus_map(plant, gains).loci)
        np.testing.assert_array_equal(root_locus(plant, (0.5,), gains).loci, theirs)
        np.testing.assert_array_equal(rightmost_real_parts(plant, gains), theirs.real.max(axis=1))
    rl = root_locus(published_plant())  # the default gains of Fig. 10
    theirs = control.root_locus_map(published_plant(), rl.gains)
    np.testing.assert_array_equal(rl.loci, np.asarray(theirs.loci))
