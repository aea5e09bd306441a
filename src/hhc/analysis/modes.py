"""Poles and zeros as modes: natural frequency (Hz) and damping ratio (Section IV-B)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["Mode", "modes", "transmission_modes"]


@dataclass(frozen=True)
class Mode:
    """A root s (1/s) of a pole or zero polynomial, or a complex pair shown once (Im > 0)."""

    root: complex
    wn_hz: float
    zeta: float

    @classmethod
    def from_root(cls, root: complex) -> Mode:
        wn = abs(root)
        zeta = -root.real / wn if wn > 0 else 1.0
        return cls(complex(root), wn / (2.0 * np.pi), float(zeta))

    def to_dict(self) -> dict[str, float]:
        d = asdict(self)
        d["re"] = self.root.real
        d["im"] = self.root.imag
        del d["root"]
        return d


def modes(roots: np.ndarray, origin_tol: float = 1e-6) -> list[Mode]:
    """Non-trivial modes of ``roots``, fastest first (the order Section IV-B lists them).

    Roots within ``origin_tol`` (1/s) of the origin (the integrator of the velocity input,
    rigid-body modes) are trivial and dropped; a complex pair is listed once, by its
    member with positive imaginary part.
    """
    out = []
    for r in np.asarray(roots, dtype=complex):
        if abs(r) <= origin_tol or r.imag < -origin_tol:
            continue
        out.append(
            Mode.from_root(
                complex(r.real, abs(r.imag)) if abs(r.imag) > origin_tol else complex(r.real, 0.0)
            )
        )
    return sorted(out, key=lambda m: m.wn_hz, reverse=True)


def transmission_modes(sys) -> tuple[list[Mode], list[Mode]]:
    """(poles, zeros) of a python-control SISO system as :class:`Mode` lists."""
    return modes(sys.poles()), modes(sys.zeros())
