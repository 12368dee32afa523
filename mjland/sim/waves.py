"""Irregular sea: JONSWAP spectra, WMO sea states and the ship-deck motion they drive."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

_SIGMA_BELOW_PEAK = 0.07  # (-) JONSWAP peak width for w <= wp, DNV-RP-C205
_SIGMA_ABOVE_PEAK = 0.09  # (-) JONSWAP peak width for w > wp, DNV-RP-C205
_GAMMA_NORMALISATION = 0.287  # (-) DNV's (1 - 0.287 ln gamma) factor keeping m0 close to Hs^2/16
_DNV_STEEP_LIMIT = 3.6  # (s m^-1/2) Tp/sqrt(Hs) at or below which DNV sets gamma = 5
_DNV_SWELL_LIMIT = 5.0  # (s m^-1/2) Tp/sqrt(Hs) at or above which DNV sets gamma = 1
_DNV_STEEP_GAMMA = 5.0  # (-) DNV's gamma for steep (young) seas
_DNV_EXP_OFFSET = 5.75  # (-) DNV's gamma = exp(5.75 - 1.15 Tp/sqrt(Hs)) in between
_DNV_EXP_SLOPE = 1.15  # (s^-1 m^1/2)
# Below wp / 10 the exp(-5/4 (wp/w)^4) term is exactly 0.0 in float64, so clipping wp/w there
# changes no value and keeps w^-5 from overflowing near w = 0.
_MAX_PEAK_RATIO = 10.0  # (-)
_RANDOM_CODE_LIMIT = 6  # highest WMO code drawn when the sea state is left to chance


@dataclass(frozen=True)
class SeaState:
    """One WMO sea-state code with its Bales (1983) period and mjland's deck-motion amplitudes."""

    code: int
    description: str
    hs_range: tuple[float, float]  # (m) significant wave height range, WMO
    tp: float  # (s) most-probable peak period, Bales (1983) North Atlantic
    tp_range: tuple[float, float]  # (s) 5-95 % range of the peak period
    pitch_deg: float  # (deg) significant pitch amplitude of the deck, 2 sqrt(m0)
    roll_deg: float  # (deg) significant roll amplitude of the deck, 2 sqrt(m0)


# Hs ranges are WMO's, Tp and its 5-95 % range are Bales (1983). Conventions that are mjland's:
# - codes 0 and 1 have no Bales period; they reuse code 2's (7.5 s, 3.3-12.8 s), which matters
#   little because heave there is at most a few centimetres;
# - WMO leaves code 9 open above 14 m; mjland closes it at 20 m so Hs can be drawn uniformly;
# - pitch/roll amplitudes are an engineering table representative of a 100-130 m frigate or
#   destroyer, not figures from a seed paper.
SEA_STATES: dict[int, SeaState] = {
    state.code: state
    for state in (
        SeaState(0, "calm (glassy)", (0.0, 0.0), 7.5, (3.3, 12.8), 0.0, 0.0),
        SeaState(1, "calm (rippled)", (0.0, 0.1), 7.5, (3.3, 12.8), 0.1, 0.2),
        SeaState(2, "smooth (wavelets)", (0.1, 0.5), 7.5, (3.3, 12.8), 0.3, 0.8),
        SeaState(3, "slight", (0.5, 1.25), 7.5, (5.0, 14.8), 0.7, 2.0),
        SeaState(4, "moderate", (1.25, 2.5), 8.8, (6.1, 15.2), 1.5, 4.0),
        SeaState(5, "rough", (2.5, 4.0), 9.7, (8.3, 15.5), 2.5, 7.0),
        SeaState(6, "very rough", (4.0, 6.0), 12.4, (9.8, 16.2), 4.0, 10.0),
        SeaState(7, "high", (6.0, 9.0), 15.0, (11.8, 18.5), 5.5, 14.0),
        SeaState(8, "very high", (9.0, 14.0), 16.4, (14.2, 18.6), 7.0, 18.0),
        SeaState(9, "phenomenal", (14.0, 20.0), 20.0, (18.0, 23.7), 8.0, 22.0),
    )
}


class UniformSource(Protocol):
    """Anything that draws uniform numbers like ``np.random.RandomState.uniform``."""

    def uniform(self, low: Any = ..., high: Any = ..., size: Any = ...) -> Any: ...


def _check_height(hs: float) -> None:
    if not (math.isfinite(hs) and hs >= 0.0):
        raise ValueError(f"significant wave height hs={hs!r} m must be finite and >= 0")


def _check_period(tp: float) -> None:
    if not (math.isfinite(tp) and tp > 0.0):
        raise ValueError(f"peak period tp={tp!r} s must be finite and > 0")


def _check_height_and_period(hs: float, tp: float) -> None:
    _check_height(hs)
    _check_period(tp)


def _check_code(code: Any) -> int:
    is_integer = isinstance(code, int | np.integer) and not isinstance(code, bool | np.bool_)
    if not is_integer or int(code) not in SEA_STATES:
        raise ValueError(
            f"unknown sea-state code {code!r}; valid WMO codes are the integers "
            f"{', '.join(str(c) for c in SEA_STATES)}"
        )
    return int(code)


def dnv_gamma(hs: float, tp: float) -> float:
    """Returns DNV-RP-C205's JONSWAP peak-shape parameter for a sea of (hs m, tp s)."""
    _check_height_and_period(hs, tp)
    if hs == 0.0:
        # A flat sea is the limit Tp/sqrt(Hs) -> infinity: Pierson-Moskowitz.
        return 1.0
    ratio = tp / math.sqrt(hs)
    if ratio <= _DNV_STEEP_LIMIT:
        return _DNV_STEEP_GAMMA
    if ratio >= _DNV_SWELL_LIMIT:
        return 1.0
    return math.exp(_DNV_EXP_OFFSET - _DNV_EXP_SLOPE * ratio)


def _resolve_gamma(gamma: float | str, hs: float, tp: float) -> float:
    if isinstance(gamma, str):
        if gamma != "dnv":
            raise ValueError(f"gamma={gamma!r}: expected a number >= 1 or the string 'dnv'")
        return dnv_gamma(hs, tp)
    if not (math.isfinite(gamma) and gamma >= 1.0):
        raise ValueError(f"gamma={gamma!r} must be >= 1 (1 is Pierson-Moskowitz) or 'dnv'")
    return float(gamma)


def jonswap_spectrum(
    omega: ArrayLike, hs: float, tp: float, gamma: float | str = 3.3
) -> np.ndarray:
    """Returns the DNV-RP-C205 JONSWAP spectrum S(omega) in m^2 s/rad at omega in rad/s.

    ``gamma="dnv"`` picks the peak shape with :func:`dnv_gamma`. Frequencies <= 0 and a flat sea
    (``hs == 0``) give zeros.
    """
    _check_height_and_period(hs, tp)
    gamma = _resolve_gamma(gamma, hs, tp)
    omega = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp
    positive = omega > 0.0
    peak_ratio = np.divide(wp, omega, out=np.full(omega.shape, np.inf), where=positive)
    peak_ratio = np.minimum(peak_ratio, _MAX_PEAK_RATIO)
    # 5/16 Hs^2 wp^4 w^-5 rewritten as 5/16 Hs^2 (wp/w)^5 / wp so that no power overflows.
    pierson_moskowitz = 5.0 / 16.0 * hs**2 / wp * peak_ratio**5 * np.exp(-1.25 * peak_ratio**4)
    sigma = np.where(omega <= wp, _SIGMA_BELOW_PEAK, _SIGMA_ABOVE_PEAK)
    peak_enhancement = gamma ** np.exp(-((omega - wp) ** 2) / (2.0 * sigma**2 * wp**2))
    normalisation = 1.0 - _GAMMA_NORMALISATION * math.log(gamma)
    return np.where(positive, normalisation * pierson_moskowitz * peak_enhancement, 0.0)


def _cosine_ramp(t: np.ndarray, ramp_s: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Returns the start-up weight r(t) and dr/dt: 0 before t = 0, 1 after ramp_s.

    ``ramp_s`` may be one duration or one per element of ``t``; a duration of 0 means no ramp.
    """
    ramp_s = np.asarray(ramp_s, dtype=float)
    if ramp_s.shape != np.shape(t):  # a running world's call passes one per world already
        ramp_s = np.broadcast_to(ramp_s, np.shape(t))
    ramped = ramp_s > 0.0
    duration = np.where(ramped, ramp_s, 1.0)
    fraction = np.minimum(np.maximum(t / duration, 0.0), 1.0)  # np.clip's arithmetic
    weight = np.where(ramped, 0.5 * (1.0 - np.cos(math.pi * fraction)), 1.0)
    inside = ramped & (t > 0.0) & (t < ramp_s)
    # Evaluated only strictly inside so that the derivative is exactly 0 at both ends.
    rate = np.where(inside, 0.5 * math.pi / duration * np.sin(math.pi * fraction), 0.0)
    return weight, rate


@dataclass(frozen=True, eq=False)
class WaveProfile:
    """Sum of cosines; amplitudes/omegas/phases have shape (..., K), with optional world axes.

    ``x(t) = r(t) * sum_k a_k cos(w_k t + phi_k)`` with a cosine ramp ``r`` rising from 0 at
    ``t = 0`` to 1 at ``t = ramp_s`` (0 before the start), so the deck starts at rest.

    Broadcasting rule: the shape of ``t`` is broadcast (numpy rules) against the leading shape
    ``L`` of the arrays (everything but the last, component, axis), and the result has the
    broadcast shape. Hence a single-world profile (``L == ()``) evaluated at ``t`` of shape
    ``(T,)`` returns ``(T,)``; a stacked profile (``L == (N,)``) evaluated at a scalar or at one
    time per world (``t`` of shape ``(N,)``) returns ``(N,)``; and ``t`` of shape ``(T, 1)``
    evaluates every world over a time series, returning ``(T, N)``.

    The arrays are copied and made read-only, so a profile cannot change after it is built.
    """

    amplitudes: np.ndarray  # (units of the motion) a_k
    omegas: np.ndarray  # (rad/s) w_k
    phases: np.ndarray  # (rad) phi_k
    ramp_s: float  # (s) duration of the cosine start-up ramp

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("amplitudes", "omegas", "phases"):
            array = np.array(getattr(self, name), dtype=float)
            if array.ndim == 0:
                raise ValueError(f"{name} must have a component axis, shape (..., K); got a scalar")
            array.setflags(write=False)
            arrays[name] = array
        shapes = {name: array.shape for name, array in arrays.items()}
        if len(set(shapes.values())) != 1:
            raise ValueError(f"amplitudes, omegas and phases must share one shape; got {shapes}")
        if not (math.isfinite(self.ramp_s) and self.ramp_s >= 0.0):
            raise ValueError(f"ramp_s={self.ramp_s!r} s must be finite and >= 0")
        for name, array in arrays.items():
            object.__setattr__(self, name, array)
        object.__setattr__(self, "ramp_s", float(self.ramp_s))

    def _phase_and_ramp(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        leading = self.amplitudes.shape[:-1]
        try:
            np.broadcast_shapes(t.shape, leading)
        except ValueError:
            raise ValueError(
                f"times of shape {t.shape} do not broadcast against the profile's world shape "
                f"{leading}; pass a scalar, one time per world, or a time axis for one world"
            ) from None
        phase = self.omegas * t[..., np.newaxis] + self.phases
        weight, rate = _cosine_ramp(t, self.ramp_s)
        return phase, weight, rate

    def position(self, t: ArrayLike) -> np.ndarray:
        """Returns the motion at time(s) ``t`` in s; see the class docstring for shapes."""
        phase, weight, _ = self._phase_and_ramp(t)
        return weight * np.sum(self.amplitudes * np.cos(phase), axis=-1)

    def velocity(self, t: ArrayLike) -> np.ndarray:
        """Returns d position / dt at time(s) ``t``, the ramp's own rate included."""
        return self.position_and_velocity(t)[1]

    def position_and_velocity(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Returns (position, velocity) at time(s) ``t``, sharing one evaluation of the phases."""
        phase, weight, rate = self._phase_and_ramp(t)
        wave = np.sum(self.amplitudes * np.cos(phase), axis=-1)
        wave_rate = -np.sum(self.amplitudes * self.omegas * np.sin(phase), axis=-1)
        return weight * wave, rate * wave + weight * wave_rate

    def surface(self, t: float, x: ArrayLike, gravity: float = 9.81) -> np.ndarray:
        """Returns the sea surface's elevation (len(x),) at time ``t`` of long-crested deep-water
        waves travelling towards -x whose elevation at x = 0 is this (one-world) profile.

        ``eta(x, t) = r(t) * sum_k a_k cos(w_k t + k_k x + phi_k)``, ``k_k = w_k^2 / g``, the
        deep-water dispersion relation: each component keeps its phase speed g / w_k.
        """
        if self.amplitudes.ndim != 1:
            raise ValueError("surface takes a one-world profile (amplitudes of shape (K,))")
        x = np.asarray(x, dtype=float)
        wavenumbers = self.omegas**2 / gravity
        phase = self.omegas * float(t) + wavenumbers * x[..., np.newaxis] + self.phases
        weight, _ = _cosine_ramp(np.asarray(float(t)), self.ramp_s)
        return weight * np.sum(self.amplitudes * np.cos(phase), axis=-1)

    @staticmethod
    def stack(profiles: Sequence[WaveProfile]) -> WaveProfile:
        """Returns one profile with a new leading world axis holding ``profiles`` in order."""
        profiles = list(profiles)
        if not profiles:
            raise ValueError("stack needs at least one WaveProfile; got none")
        shapes = {p.amplitudes.shape for p in profiles}
        if len(shapes) != 1:
            raise ValueError(f"profiles must share one shape (same K) to stack; got {shapes}")
        ramps = {p.ramp_s for p in profiles}
        if len(ramps) != 1:
            raise ValueError(f"profiles must share one ramp_s to stack; got {sorted(ramps)} s")
        return WaveProfile(
            amplitudes=np.stack([p.amplitudes for p in profiles]),
            omegas=np.stack([p.omegas for p in profiles]),
            phases=np.stack([p.phases for p in profiles]),
            ramp_s=profiles[0].ramp_s,
        )


class RunningWaves:
    """Sums of cosines for N worlds whose clocks advance by a fixed step, by phasor rotation.

    Holds per world the phasors ``exp(i (w_k t + phi_k))``; when a world's time has advanced
    by exactly one step since the last call, its phasors are multiplied by ``exp(i w_k dt)``
    instead of re-evaluating cosines (a complex multiply per component instead of a cos and a
    sin). Any other time (a reset, a skipped step) recomputes that world's phasors from
    scratch. The rotation's rounding drift is about 1e-16 per step, 1e-12 over a 60 s episode.

    Arrays have shape (N, A, K): N worlds, A series each (e.g. heave, pitch, roll), K
    components. Worlds are (re)filled with `set`; `position_and_velocity(time)` takes (N,).
    """

    def __init__(self, num_worlds: int, num_series: int, num_components: int, dt: float) -> None:
        shape = (num_worlds, num_series, num_components)
        self.amplitudes, self.omegas, self.phases = (
            np.zeros(shape),
            np.zeros(shape),
            np.zeros(shape),
        )
        self.ramp_s = np.zeros(num_worlds)
        self._amplitude_rates = np.zeros(shape)  # amplitudes x omegas, made once per `set`
        self._dt = float(dt)
        self._rotation = np.ones(shape, dtype=complex)
        self._phasor = np.ones(shape, dtype=complex)
        self._time = np.full(num_worlds, np.nan)

    def set(self, world: int, profile: WaveProfile) -> None:
        """Sets world's A series from a profile of shape (A, K) (e.g. WaveProfile.stack)."""
        self.amplitudes[world] = profile.amplitudes
        self.omegas[world] = profile.omegas
        self.phases[world] = profile.phases
        self.ramp_s[world] = profile.ramp_s
        self._amplitude_rates[world] = self.amplitudes[world] * self.omegas[world]
        self._rotation[world] = np.exp(1j * self.omegas[world] * self._dt)
        self._time[world] = np.nan

    def position_and_velocity(self, time: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Returns (position, velocity) (N, A) at each world's time (N,), ramp included."""
        time = self._advance(time)
        wave = np.add.reduce(self.amplitudes * self._phasor.real, axis=-1)
        wave_rate = -np.add.reduce(self._amplitude_rates * self._phasor.imag, axis=-1)
        if self._past_ramps(time):
            return wave, wave_rate
        weight, rate = _cosine_ramp(time, self.ramp_s)
        return weight[:, None] * wave, rate[:, None] * wave + weight[:, None] * wave_rate

    def position(self, time: ArrayLike) -> np.ndarray:
        """Returns position_and_velocity(time)[0] without computing the velocity."""
        time = self._advance(time)
        wave = np.add.reduce(self.amplitudes * self._phasor.real, axis=-1)
        if self._past_ramps(time):
            return wave
        weight, _ = _cosine_ramp(time, self.ramp_s)
        return weight[:, None] * wave

    def _past_ramps(self, time: np.ndarray) -> bool:
        """Returns whether every world is at or past the end of its start-up ramp, where the
        ramp's weight is exactly 1 and its rate exactly 0 (cos(pi) is -1 in floating point),
        so that the sums stand as they are: most steps skip the ramp's arithmetic."""
        return bool(np.logical_and.reduce(time >= self.ramp_s))

    def _advance(self, time: ArrayLike) -> np.ndarray:
        """Brings every world's phasors to its time (N,), which it returns as an array."""
        time = np.asarray(time, dtype=float)
        advanced = time == self._time + self._dt
        fresh = ~advanced & (time != self._time)
        if advanced.all():  # the common step: in place, without gathering by mask
            self._phasor *= self._rotation
        elif advanced.any():
            self._phasor[advanced] *= self._rotation[advanced]
        if fresh.any():
            angle = self.omegas[fresh] * time[fresh, None, None] + self.phases[fresh]
            self._phasor[fresh] = np.exp(1j * angle)
        self._time = time.copy()
        return time


@functools.lru_cache(maxsize=16)
def geometric_edges(low: float, high: float, count: int) -> np.ndarray:
    """Returns np.geomspace(low, high, count), made once per arguments (read-only): the bin
    edges of every episode's components are these multiples of its corner frequency, and
    geomspace costs more than the rest of a draw."""
    edges = np.geomspace(low, high, count)
    edges.setflags(write=False)
    return edges


def synthesize(
    random: UniformSource,
    hs: float,
    tp: float,
    gamma: float | str = 3.3,
    n_components: int = 128,
    band: tuple[float, float] = (0.5, 5.0),
    ramp_s: float = 5.0,
) -> WaveProfile:
    """Returns a random-phase wave elevation (m) whose 4 sqrt(m0) is exactly ``hs``.

    Components sit over ``band`` x wp in geometrically spaced bins, one at a random frequency
    inside each bin so that the series never repeats; ``a_k = sqrt(2 S(w_k) dw_k)`` and then all
    amplitudes are rescaled so that ``4 sqrt(sum a_k^2 / 2) == hs``, which corrects both the
    band's truncation and JONSWAP's normalisation error. ``random`` supplies ``n_components``
    bin offsets then ``n_components`` phases, whatever ``hs`` is, so the stream advances the
    same way for a flat sea.
    """
    _check_height_and_period(hs, tp)
    if n_components < 1:
        raise ValueError(f"n_components={n_components!r} must be >= 1")
    low, high = band
    if not 0.0 < low < high:
        raise ValueError(f"band={band!r} must be (low, high) multiples of wp with 0 < low < high")
    wp = 2.0 * math.pi / tp
    edges = wp * geometric_edges(low, high, n_components + 1)
    widths = np.diff(edges)
    offsets = np.asarray(random.uniform(0.0, 1.0, n_components), dtype=float)
    phases = np.asarray(random.uniform(0.0, 2.0 * math.pi, n_components), dtype=float)
    omegas = edges[:-1] + offsets * widths
    amplitudes = np.sqrt(2.0 * jonswap_spectrum(omegas, hs, tp, gamma) * widths)
    band_height = 4.0 * math.sqrt(float(np.sum(amplitudes**2)) / 2.0)
    if band_height > 0.0:
        amplitudes *= hs / band_height
    return WaveProfile(amplitudes=amplitudes, omegas=omegas, phases=phases, ramp_s=ramp_s)


def _code_for_height(hs: float) -> int:
    """Returns the WMO code whose Hs range holds ``hs`` (upper bounds inclusive)."""
    for code, state in SEA_STATES.items():
        if hs <= state.hs_range[1]:
            return code
    return max(SEA_STATES)


def draw_sea_state(
    random: UniformSource,
    sea_state: int | None = None,
    hs: float | None = None,
    tp: float | None = None,
) -> tuple[int, float, float]:
    """Returns ``(code, hs m, tp s)`` for one episode.

    ``sea_state=None`` draws the code uniformly from 0-6, or, if ``hs`` is given, takes the code
    whose WMO range holds it. ``hs`` is drawn uniformly in the code's range unless given; ``tp``
    is the code's most-probable Bales period unless given. Two numbers are always drawn from
    ``random`` (code, then Hs), used or not, so that what is drawn afterwards does not depend on
    which values were overridden.
    """
    if sea_state is not None:
        sea_state = _check_code(sea_state)
    if hs is not None:
        _check_height(hs)
    if tp is not None:
        _check_period(tp)
    code_draw = float(random.uniform(0.0, _RANDOM_CODE_LIMIT + 1.0))
    if sea_state is not None:
        code = sea_state
    elif hs is not None:
        code = _code_for_height(float(hs))
    else:
        # min() guards the measure-zero draw of exactly the upper bound.
        code = min(int(code_draw), _RANDOM_CODE_LIMIT)
    state = SEA_STATES[code]
    height_draw = float(random.uniform(*state.hs_range))
    return (
        code,
        height_draw if hs is None else float(hs),
        state.tp if tp is None else float(tp),
    )


def deck_motion(
    random: UniformSource,
    code: int,
    hs: float,
    tp: float,
    gamma: float | str = 3.3,
    n_components: int = 128,
    ramp_s: float = 5.0,
) -> dict[str, WaveProfile]:
    """Returns the deck's ``{"heave": m, "pitch": rad, "roll": rad}`` motion profiles.

    Heave follows the wave (RAO 1). Pitch and roll share the wave spectrum's shape (same Tp,
    gamma) with independent phases; their significant amplitude 2 sqrt(m0) is the code's
    ``pitch_deg`` / ``roll_deg`` at the middle of its Hs range and scales linearly with ``hs``
    (mjland's choice), so a motion grows continuously with the wave height inside a code. A
    code whose range has zero middle (code 0) has no pitch or roll. Draws heave, then pitch,
    then roll from ``random``.
    """
    state = SEA_STATES[_check_code(code)]
    _check_height_and_period(hs, tp)
    # Resolved once from the wave: DNV's rule applied to an angle "height" would be meaningless.
    gamma = _resolve_gamma(gamma, hs, tp)
    middle = 0.5 * (state.hs_range[0] + state.hs_range[1])
    growth = hs / middle if middle > 0.0 else 0.0

    def angle(significant_deg: float) -> WaveProfile:
        # synthesize() normalises 4 sqrt(m0); an angle's significant amplitude is 2 sqrt(m0).
        significant_rad = math.radians(significant_deg) * growth
        return synthesize(random, 2.0 * significant_rad, tp, gamma, n_components, ramp_s=ramp_s)

    heave = synthesize(random, hs, tp, gamma, n_components, ramp_s=ramp_s)
    pitch = angle(state.pitch_deg)
    roll = angle(state.roll_deg)
    return {"heave": heave, "pitch": pitch, "roll": roll}
