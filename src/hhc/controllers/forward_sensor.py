"""Forward-looking sensors that see crop, lose readings, and the ground extracted from them.

The look-ahead feedforward of :mod:`hhc.controllers.lookahead` needs the ground ahead of
the header. A real forward sensor looks at standing crop (:class:`~hhc.terrain.crop.CropLayer`):

- ``kind = "lidar"``: a scanning lidar (a 2D line scanner across the header width), each
  sweep ``returns_per_sweep`` returns, spread ``footprint_m`` along the path around the
  measured spot ``lead_m`` ahead of the cutter bar; every return lands on the canopy, the
  stubble or, with the crop's ground-return share, the ground;
- ``kind = "ultrasonic"``: a single-beam ultrasonic range sensor at 10-40 Hz: one echo per
  reading from the nearest surface in its cone, the ground only where a gap in the canopy
  lets the beam through (with the crop's ground-return share).

Range noise is Gaussian (``noise_std_m``). Readings are lost in gaps
(:class:`Dropouts`: dust, wet crop, headland turns).

**Ground extraction in distance** (:meth:`ForwardSensor.estimate`): the returns are gathered
in a travel window ``window_m`` centred on each output spot (every ``step_m``), as lidar
ground segmentation does with the "lowest point representative" (Zermas, Izzat and
Papanikolopoulos, "Fast segmentation of 3D point clouds", ICRA 2017): the LPR is the mean of
the ``lpr_returns`` lowest returns of the window (5: the lowest returns are ground unless
the window has none); the returns within ``gate_m`` above it are ground candidates, and a
straight line fitted to them (least squares in distance, so a window that is half empty
after a gap is not biased by the slope) gives the ground's slope. Stubble still lies among
the candidates, but only above the ground: the level is taken from the candidates below the
line alone (one-sided: their mean plus sigma sqrt(2/pi) for Gaussian range noise of
standard deviation sigma, iterated three times from the median), which the contamination
does not reach. On field-iso-c with 20 % ground returns this takes the lidar's ground
error from 1.2 cm (the line alone) to 0.55 cm. Working in
distance, not time, keeps the window the same patch of ground at any speed. The estimate of
a spot is known once the sensor's spot has passed the window's far edge.

**Confidence**: ``min(1, n_ground / full_confidence_returns) * min(1, span / (0.8 window))
* clip((seen - 0.5) / 0.3, 0, 1)`` with ``span`` the distance the window's ground returns
cover and ``seen`` the share of the window's readings that were not lost: no returns (a
dropout) gives 0, a sparse crop gap gives a few, a window half refilled after a gap (its
line extrapolated) half, and a window with a lost stretch inside it (its line fitted across
the hole, its lowest returns fewer) full confidence only if it lost at most a fifth of its
readings, none if it lost half. A window whose ground lies more than ``track_gate_m``
(0.25 m, chosen: below the shortest canopy of 0.6 m, above the ground's change over a window
on rough ISO ground) from the fused ground so far saw only canopy: its confidence is 0. The
estimates are fused along the path with the confidence as the gain, g_j = g_{j-1} + c_j
(raw_j - g_{j-1}): a confident spot is taken as it is, a spot with few ground returns moves
the estimate little.

**Fallback and return.** Below a confidence of :data:`FALLBACK_CONFIDENCE` the estimate is
held (the *fallback*): a held target makes the feedforward's velocity zero, so the
feedforward fades out to feedback alone. The stretch held reaches over its edges to the
last and the first spot of full confidence (the windows that overlap the gap, whose
confidence falls towards it: their estimates extrapolate part-empty windows; held from the
last good spot, the target falls back at once and continuously). The sensor looks
``lead_m`` ahead, so a stretch lost in a short gap is often seen past before the header's
preview reaches it: once its far edge is known, the stretch is filled by a straight line
between its edges and the fused estimate re-seeded from the first full window past it.
Where the preview already reads the held stretch then (the estimate re-acquired), the
switch to the fill would step the target by the difference J (measured: 1.8 cm within
80 ms on field-iso-c, the cause of a 2.7 % larger command step with dropouts); instead the
preview takes the jump up as an offset that fades out along its travel, a raised cosine over
``max(blend_m, stretch length)`` (:meth:`GroundEstimate.at`): the confidence may fall at
once but recovers at a rate bounded in travel distance, pi |J| / (2 L) per metre, no steeper
than the ground that changed by J across the lost stretch. ``blend_m`` = 2.5 m (chosen: the
distance of the longest default gap, 1 s, at the 2.5 m/s harvest speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from hhc.errors import check_number
from hhc.terrain.crop import CropLayer
from hhc.terrain.profiles import Terrain

__all__ = ["Dropouts", "ForwardSensor", "GroundEstimate", "SensorKind", "FALLBACK_CONFIDENCE"]

SensorKind = Literal["lidar", "ultrasonic"]

#: Confidence below which the feedforward counts as in fallback (for the reported share).
FALLBACK_CONFIDENCE = 0.5


@dataclass(frozen=True)
class Dropouts:
    """Lost readings: gaps of uniform length in (0, ``max_gap_s``] that cover a share
    ``share`` of the time on average, between them good spells of at least a tenth of
    ``max_gap_s`` plus an exponentially distributed time (an alternating renewal process,
    seeded). A share above about 0.8 cannot keep the minimum spell and is not reached."""

    share: float = 0.0
    max_gap_s: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.share) and 0.0 <= self.share < 1.0):
            raise ValueError(f"dropout share = {self.share!r}: expected a share in [0, 1)")
        check_number("max_gap_s", self.max_gap_s, low=0.0, strict=True)

    def lost(self, t_s: np.ndarray) -> np.ndarray:
        """True where a reading at ``t_s`` (ascending) is lost."""
        t = np.asarray(t_s, dtype=float)
        out = np.zeros(t.shape, dtype=bool)
        if self.share == 0.0 or t.size == 0:
            return out
        rng = np.random.default_rng(self.seed)
        mean_gap = 0.5 * self.max_gap_s
        mean_up = mean_gap * (1.0 - self.share) / self.share
        # a good spell lasts at least a tenth of the longest gap, so two gaps never merge
        # into one longer than max_gap_s (with a spacing of the readings to spare)
        spacing = float(np.min(np.diff(t))) if t.size > 1 else 0.0
        min_up = max(0.1 * self.max_gap_s, 2.0 * spacing)
        exp_mean = max(mean_up - min_up, 1e-9)
        now, end = float(t[0]), float(t[-1])
        now += min_up + rng.exponential(exp_mean)
        while now < end:
            gap = rng.uniform(0.0, self.max_gap_s)
            lo, hi = np.searchsorted(t, [now, now + gap])
            out[lo:hi] = True
            now += gap + min_up + rng.exponential(exp_mean)
        return out


@dataclass(frozen=True, eq=False)
class GroundEstimate:
    """The extracted ground along the path.

    ``x_m`` the spots; ``z_m`` the fused ground, with the spots of a fallback stretch filled
    in by a straight line between its edges; ``held_m`` the same before that fill (the
    fallback stretch held at the last confident value); ``raw_m`` the window estimates
    (NaN where no ground return); ``confidence`` (0-1); ``known_at_s`` the time each spot's
    window is complete; ``filled_at_s`` the time its fill is known (the stretch's far edge
    complete; = ``known_at_s`` outside fallback stretches); ``stretch_m`` the length of
    the fallback stretch a spot lies in (0 outside them).
    """

    x_m: np.ndarray
    z_m: np.ndarray
    held_m: np.ndarray
    raw_m: np.ndarray
    confidence: np.ndarray
    known_at_s: np.ndarray
    filled_at_s: np.ndarray
    stretch_m: np.ndarray

    def at(
        self, query_m: np.ndarray, t_s: np.ndarray, blend_m: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ground m, confidence, in fallback) along a preview read at ``query_m[i]`` as
        known at ``t_s[i]`` (one series: times ascending, the query moving with the machine).

        A spot whose window is not complete holds the newest known spot. A spot of a
        fallback stretch reads the held value until the stretch's far edge is known, then
        the filled line. Where the read switches between the two (the preview inside a
        stretch when its fill becomes known: the estimate re-acquired after a gap), the
        series would jump by their difference J; instead the jump is taken up by an offset
        that starts at -J and fades out along the query's travel over ``max(blend_m,
        stretch length)`` (a raised cosine in distance: the offset moves by at most
        pi |J| / (2 L) per metre, no steeper than the ground that changed by J across the
        lost stretch, and it starts and ends with zero slope). Confidence may fall at once
        (a held value is continuous with the ground before it); it recovers at a rate
        bounded in travel distance. In fallback: the spot's window is not complete yet, or
        the spot is in a fallback stretch (widened to its edges) whose fill is not known
        yet: the read is a held value."""
        query_m = np.asarray(query_m, dtype=float)
        t_s = np.asarray(t_s, dtype=float)
        newest = np.clip(np.searchsorted(self.known_at_s, t_s + 1e-12, side="right") - 1, 0, None)
        late = query_m > self.x_m[newest]
        q = np.where(late, self.x_m[newest], query_m)
        held = np.interp(q, self.x_m, self.held_m)
        filled = np.interp(q, self.x_m, self.z_m)
        j = np.clip(np.searchsorted(self.x_m, q), 0, self.x_m.size - 1)
        known = t_s >= self.filled_at_s[j]
        z = np.where(known, filled, held)
        if z.size > 1:
            switch = np.flatnonzero(known[1:] != known[:-1]) + 1
            if switch.size:
                jump = np.where(known[switch], 1.0, -1.0) * (filled - held)[switch]
                travel = np.concatenate(([0.0], np.cumsum(np.abs(np.diff(query_m)))))
                length = np.maximum(blend_m, self.stretch_m[j[switch]])
                z = z - _fading_offsets(travel, switch, jump, length)
        conf = np.interp(q, self.x_m, self.confidence)
        fallback = late | (~known & (self.stretch_m[j] > 0))  # reading a held value
        return z, conf, fallback

    def error_rms_m(self, terrain: Terrain, x_min_m: float, x_max_m: float) -> float:
        """RMS of the fused ground against the true ground over [x_min, x_max], m."""
        keep = (self.x_m >= x_min_m) & (self.x_m <= x_max_m)
        truth = np.asarray(terrain.elevation_m(self.x_m[keep]), dtype=float)
        return float(np.sqrt(np.mean((self.z_m[keep] - truth) ** 2)))


def _edge_stretches(low: np.ndarray, conf: np.ndarray, reach: int) -> list[tuple[int, int]]:
    """(first, last) spot of each fallback stretch: the runs of ``low`` spots, widened over
    their edges, the spots whose confidence falls monotonically towards the stretch while
    below 1 (at most ``reach`` spots, a window: the windows that overlap the gap, whose
    estimate extrapolates a part-empty window), merged where they meet."""
    edges = np.flatnonzero(np.diff(np.r_[0, low.astype(np.int8), 0]))
    out: list[tuple[int, int]] = []
    n = conf.size
    for a, end in zip(edges[::2], edges[1::2], strict=True):
        b = int(end) - 1
        a = int(a)
        for _ in range(reach):
            if a > 0 and conf[a - 1] < 1.0 and conf[a - 1] >= conf[a]:
                a -= 1
            else:
                break
        for _ in range(reach):
            if b < n - 1 and conf[b + 1] < 1.0 and conf[b + 1] >= conf[b]:
                b += 1
            else:
                break
        if out and a <= out[-1][1] + 1:
            out[-1] = (out[-1][0], max(b, out[-1][1]))
        else:
            out.append((a, b))
    return out


def _fading_offsets(
    travel_m: np.ndarray, starts: np.ndarray, jumps: np.ndarray, lengths_m: np.ndarray
) -> np.ndarray:
    """Sum over events e of jumps[e] * (1 - s) from sample starts[e] on, s a raised cosine
    of the travel since the event over lengths_m[e] (0 at the event, 1 from then on)."""
    out = np.zeros(travel_m.size)
    for k, jump, length in zip(starts, jumps, lengths_m, strict=True):
        if jump == 0.0:
            continue
        end = int(np.searchsorted(travel_m, travel_m[k] + length, side="right"))
        u = (travel_m[k:end] - travel_m[k]) / length
        out[k:end] += jump * (0.5 + 0.5 * np.cos(np.pi * u))
    return out


#: Defaults per kind: (sample rate Hz, returns per reading, range noise m, window m,
#: returns for full confidence). Chosen: a 25 Hz line scanner with 60 returns across a
#: header and 2 cm range noise (automotive-grade 2D lidar); a 20 Hz ultrasonic (within the
#: 10-40 Hz of agricultural ultrasonic height sensors) with 1 cm noise and, because it
#: gives one echo per reading, a longer window and fewer returns for full confidence.
KIND_DEFAULTS: dict[str, tuple[float, int, float, float, int]] = {
    "lidar": (25.0, 60, 0.02, 1.0, 10),
    "ultrasonic": (20.0, 1, 0.01, 2.0, 3),
}


@dataclass(frozen=True, eq=False)
class ForwardSensor:
    """A forward sensor of ``kind`` over a crop (None: bare ground), with dropouts and the
    distance-domain ground extraction of the module docstring. ``None`` fields take the
    kind's default (:data:`KIND_DEFAULTS`)."""

    kind: SensorKind = "lidar"
    lead_m: float = 3.0
    crop: CropLayer | None = None
    sample_rate_hz: float | None = None
    returns_per_sweep: int | None = None
    noise_std_m: float | None = None
    footprint_m: float = 0.1
    window_m: float | None = None
    step_m: float = 0.05
    lpr_returns: int = 5
    gate_m: float = 0.08
    full_confidence_returns: int | None = None
    track_gate_m: float = 0.25
    blend_m: float = 2.5
    dropouts: Dropouts = Dropouts()
    seed: int = 0

    def __post_init__(self) -> None:
        if self.kind not in KIND_DEFAULTS:
            raise ValueError(f"sensor kind = {self.kind!r}: expected 'lidar' or 'ultrasonic'")
        rate, n, noise, window, full = KIND_DEFAULTS[self.kind]
        for name, default in (
            ("sample_rate_hz", rate),
            ("returns_per_sweep", n),
            ("noise_std_m", noise),
            ("window_m", window),
            ("full_confidence_returns", full),
        ):
            if getattr(self, name) is None:
                object.__setattr__(self, name, default)
        check_number("lead_m", self.lead_m, low=0.0)
        check_number("sample_rate_hz", self.sample_rate_hz, low=0.0, strict=True)
        check_number("noise_std_m", self.noise_std_m, low=0.0)
        check_number("footprint_m", self.footprint_m, low=0.0)
        check_number("window_m", self.window_m, low=0.0, strict=True)
        check_number("step_m", self.step_m, low=0.0, strict=True)
        check_number("gate_m", self.gate_m, low=0.0, strict=True)
        check_number("track_gate_m", self.track_gate_m, low=0.0, strict=True)
        check_number("blend_m", self.blend_m, low=0.0, strict=True)
        for name in ("returns_per_sweep", "full_confidence_returns", "lpr_returns"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} = {getattr(self, name)!r}: expected a whole number >= 1")

    # -- the raw returns ---------------------------------------------------------------
    def returns(
        self, terrain: Terrain, t_s: np.ndarray, x_header_m: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(time s, along-path position m, surface elevation m) of every return received
        (lost readings removed)."""
        t_read, centre, lost = self.readings(t_s, x_header_m)
        n = int(self.returns_per_sweep)  # type: ignore[arg-type]
        rng = np.random.default_rng(self.seed)
        spread = rng.uniform(-0.5, 0.5, (t_read.size, n)) * self.footprint_m if n > 1 else 0.0
        x = (centre[:, None] + spread).ravel()
        t = np.repeat(t_read, n)
        ground = np.asarray(terrain.elevation_m(x), dtype=float)
        if self.crop is not None:
            z, _ = self.crop.surface_m(ground, x, rng)
        else:
            z = ground
        z = z + float(self.noise_std_m) * rng.standard_normal(z.size)  # type: ignore[arg-type]
        # every reading is drawn, then the lost ones removed: the same seed gives the same
        # returns with and without dropouts (a comparison sees the gaps, not new noise)
        keep = np.repeat(~lost, n)
        t, x, z = t[keep], x[keep], z[keep]
        return t, x, z

    def readings(
        self, t_s: np.ndarray, x_header_m: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(time s, measured spot m, lost) of every reading (sweep or echo) over the run."""
        period = 1.0 / float(self.sample_rate_hz)  # type: ignore[arg-type]
        t_read = np.arange(t_s[0], t_s[-1] + 0.5 * period, period)
        centre = np.interp(t_read, t_s, x_header_m) + self.lead_m
        return t_read, centre, self.dropouts.lost(t_read)

    # -- ground extraction -------------------------------------------------------------
    def estimate(self, terrain: Terrain, t_s: np.ndarray, x_header_m: np.ndarray) -> GroundEstimate:
        """The ground along the path as extracted from the returns (module docstring).

        The last result is kept (a run asks for it once per preview horizon and offset)."""
        t_s = np.asarray(t_s, dtype=float)
        x_header_m = np.asarray(x_header_m, dtype=float)
        key = (id(terrain), t_s.size, float(t_s[0]), float(t_s[-1]), float(x_header_m[-1]))
        cached = self.__dict__.get("_cache")
        if cached is not None and cached[0] == key and cached[1] is terrain:
            return cached[2]
        out = self._estimate(terrain, t_s, x_header_m)
        object.__setattr__(self, "_cache", (key, terrain, out))
        return out

    def _estimate(
        self, terrain: Terrain, t_s: np.ndarray, x_header_m: np.ndarray
    ) -> GroundEstimate:
        t, x, z = self.returns(terrain, t_s, x_header_m)
        order = np.argsort(x, kind="stable")
        x, z = x[order], z[order]
        half = 0.5 * float(self.window_m)  # type: ignore[arg-type]
        x_lo = float(x_header_m[0]) + self.lead_m
        x_hi = float(x_header_m[-1]) + self.lead_m
        spots = np.arange(x_lo, x_hi + 0.5 * self.step_m, self.step_m)
        lo = np.searchsorted(x, spots - half)
        hi = np.searchsorted(x, spots + half, side="right")
        raw = np.full(spots.size, np.nan)
        count = np.zeros(spots.size)
        span = np.zeros(spots.size)
        window = float(self.window_m)  # type: ignore[arg-type]
        half_offset = float(self.noise_std_m) * math.sqrt(2.0 / math.pi)  # type: ignore[arg-type]
        full = int(self.full_confidence_returns)  # type: ignore[arg-type]
        for j in range(spots.size):
            a, b = lo[j], hi[j]
            if b <= a:
                continue
            zw = z[a:b]
            k = min(self.lpr_returns, zw.size)
            lpr = float(np.mean(np.partition(zw, k - 1)[:k]))
            mask = zw < lpr + self.gate_m
            xg, zg = x[a:b][mask] - spots[j], zw[mask]
            count[j] = zg.size
            if zg.size >= 3 and np.ptp(xg) > 0.25 * window:
                slope, icpt = np.polyfit(xg, zg, 1)
            else:
                slope, icpt = 0.0, float(np.mean(zg))
            # stubble and canopy lie only above the ground: the returns below the ground
            # line are ground alone, and for Gaussian range noise their mean lies
            # sigma sqrt(2 / pi) below it (a one-sided estimate, free of the contamination)
            resid = zg - (icpt + slope * xg)
            g = float(np.median(resid))
            for _ in range(3):
                low = resid[resid < g]
                if low.size < 2:
                    break
                g = float(np.mean(low)) + half_offset
            raw[j] = icpt + g
            span[j] = float(np.ptp(xg)) if zg.size > 1 else 0.0
        # quality: enough ground returns; coverage: they span the window (a window half
        # refilled after a gap extrapolates its line) and no readings of the window were lost
        # (a window with a gap inside spans it but fits its line across the hole)
        _, centre, lost = self.readings(t_s, x_header_m)
        c_all = np.concatenate(([0], np.cumsum(np.ones(centre.size))))
        c_lost = np.concatenate(([0], np.cumsum(lost)))
        r_lo = np.searchsorted(centre, spots - half)
        r_hi = np.searchsorted(centre, spots + half, side="right")
        n_read = c_all[r_hi] - c_all[r_lo]
        seen = np.where(
            n_read > 0, 1.0 - (c_lost[r_hi] - c_lost[r_lo]) / np.maximum(n_read, 1), 0.0
        )
        conf = (
            np.minimum(1.0, count / full)
            * np.minimum(1.0, span / (0.8 * window))
            * np.clip((seen - 0.5) / 0.3, 0.0, 1.0)
        )
        first = np.flatnonzero(conf > 0)
        track = float(raw[first[0]]) if first.size else 0.0
        low = np.zeros(spots.size, dtype=bool)  # below the fallback confidence
        for j in range(spots.size):
            # track gate: a window whose lowest returns lie far above the ground so far saw
            # no ground (only canopy): it carries no information about the ground
            if conf[j] > 0 and abs(raw[j] - track) > self.track_gate_m:
                conf[j] = 0.0
            if j and low[j - 1] and conf[j] >= FALLBACK_CONFIDENCE:
                track = raw[j]  # back from a fallback stretch: the held value is stale
            elif conf[j] > 0:
                track = track + conf[j] * (raw[j] - track)
            low[j] = conf[j] < FALLBACK_CONFIDENCE
        stretches = _edge_stretches(low, conf, int(round(window / self.step_m)))
        # the fused ground: confidence-weighted outside the stretches, held inside them, and
        # re-seeded on the first spot past a stretch (a full window: the held value is stale)
        held = np.empty(spots.size)
        inside = np.zeros(spots.size, dtype=bool)
        for a, b in stretches:
            inside[a : b + 1] = True
        track = float(raw[first[0]]) if first.size else 0.0
        for j in range(spots.size):
            if inside[j]:
                held[j] = held[j - 1] if j else track
                continue
            if j and inside[j - 1] and conf[j] > 0:
                track = raw[j]
            elif conf[j] > 0:
                track = track + conf[j] * (raw[j] - track)
            held[j] = track
        # a spot is known once the sensor's spot has passed the window's far edge
        x_spot = x_header_m + self.lead_m
        known = np.interp(spots + half, x_spot, t_s, right=np.inf)
        fused = held.copy()
        filled_at = known.copy()
        stretch = np.zeros(spots.size)
        for a, b in stretches:
            stretch[a : b + 1] = spots[b] - spots[a] + self.step_m
            if a == 0 or b == spots.size - 1:
                continue  # no edge to fill from: stays held
            fused[a : b + 1] = np.interp(
                spots[a : b + 1], spots[[a - 1, b + 1]], held[[a - 1, b + 1]]
            )
            filled_at[a : b + 1] = known[b + 1]
        return GroundEstimate(spots, fused, held, raw, conf, known, filled_at, stretch)
