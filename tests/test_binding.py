"""Which of the paper's two limits binds (hhc.analysis.binding; Sections IV-B and IV-C)."""

import numpy as np
import pytest

from hhc.analysis.binding import binding_limit, zeros_damped
from hhc.models.published import published_plant


def test_zeros_damped_keeps_frequencies_poles_and_gain():
    p = published_plant()
    q = zeros_damped(p, 0.5)
    assert np.allclose(sorted(np.abs(p.zeros())), sorted(np.abs(q.zeros())), rtol=1e-9)
    assert np.allclose(-q.zeros().real / np.abs(q.zeros()), 0.5, atol=1e-9)
    assert np.allclose(np.sort_complex(p.poles()), np.sort_complex(q.poles()), atol=1e-9)
    # the high-frequency gain lim s P(s): the leading coefficients' ratio, kept to 1e-12
    assert abs(q.num[0][0][0] / q.den[0][0][0] - p.num[0][0][0] / p.den[0][0][0]) < 1e-12


def test_the_delay_binds_for_the_paper_combine():
    """Eq. (20) with T = 0.3 s: removing the delay buys a tuned PI ~4x the bandwidth, damping
    the zeros with the delay kept < 1.2x; without the delay the zeros limit what is left."""
    b = binding_limit(published_plant(), 0.3)
    assert b.binding == "delay"
    assert b.delay_gain > 3.0
    assert b.zeros_gain < 1.2
    # the same tuner on the same loop as pi-tuned: |S| = 0 dB bandwidth near its 0.30 Hz
    assert 0.28 < b.bandwidth_hz < 0.33
    assert max(b.no_delay_damped_zeros_hz.values()) > 1.2 * b.no_delay_hz
    text = b.statement()
    assert "binding limit for this machine is the transport delay" in text
    assert f"{b.bandwidth_hz:.3f} Hz" in text and f"{b.no_delay_hz:.3f} Hz" in text


def test_a_short_delay_leaves_the_zeros_binding():
    """With a 20 ms valve the delay is no longer what limits: damping the zeros buys more."""
    b = binding_limit(published_plant(), 0.02)
    assert b.binding == "zeros"
    assert "non-collocated zeros" in b.statement()


def test_binding_limit_needs_a_delay():
    with pytest.raises(ValueError, match="delay_s"):
        binding_limit(published_plant(), 0.0)
