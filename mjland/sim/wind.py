"""Wind: a mean drawn per episode plus Dryden-spectrum gusts, as sums of cosines over time.

Gusts are synthesized like the sea (mjland.sim.waves): each axis is a WaveProfile whose components
follow the Dryden turbulence spectrum, with phases drawn at episode start. The wind at any time
is then a pure function of time, so N worlds evaluate it together and no random numbers are
drawn while an episode runs.

Dryden (MIL-F-8785C) longitudinal form, one-sided in angular frequency w (rad/s):

    Phi(w) = sigma^2 * (2 L / (pi V)) / (1 + (L w / V)^2),   integral over [0, inf) = sigma^2

with L the turbulence length scale and V the speed at which the frozen turbulence is carried
past the vehicle (the mean wind, for a vehicle hovering over a deck).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjland.sim.waves import WaveProfile, geometric_edges

LENGTH_SCALE = 50.0  # (m) MIL-F-8785C low-altitude L_u at about 15 m height, rounded
GUST_INTENSITY = 0.1  # (-) horizontal sigma per m/s of mean wind (MIL-F-8785C: sigma_u = 0.1 W20)
VERTICAL_RATIO = 0.5  # (-) sigma_w / sigma_u near the surface
MIN_CARRY_SPEED = 1.0  # (m/s) floor on V so calm air still has a finite gust bandwidth
MIN_SIGMA = 0.2  # (m/s) residual turbulence in calm air
_BAND = (0.05, 50.0)  # (-) frequencies span these multiples of the corner V / L
COMPONENTS = 48  # (-) cosines per axis


def dryden_spectrum(
    omega: np.ndarray, sigma: float, length_scale: float, speed: float
) -> np.ndarray:
    """Returns the Dryden gust spectrum (m^2/s^2 per rad/s) at angular frequencies omega."""
    omega = np.asarray(omega, dtype=float)
    scale = length_scale / speed
    return sigma**2 * (2.0 * scale / math.pi) / (1.0 + (scale * omega) ** 2)


def gust_axis(random: Any, sigma: float, length_scale: float, speed: float) -> WaveProfile:
    """Returns one axis of gusts with standard deviation exactly sigma (m/s), drawn from random.

    Always draws the same number of random numbers, so later draws do not depend on sigma.
    """
    corner = speed / length_scale
    edges = corner * geometric_edges(_BAND[0], _BAND[1], COMPONENTS + 1)
    omegas = edges[:-1] + random.uniform(0.0, 1.0, COMPONENTS) * np.diff(edges)
    phases = random.uniform(0.0, 2.0 * math.pi, COMPONENTS)
    amplitudes = np.sqrt(2.0 * dryden_spectrum(omegas, 1.0, length_scale, speed) * np.diff(edges))
    # Rescale so the variance sum(a^2) / 2 is sigma^2 exactly (the band misses a little).
    amplitudes *= sigma / math.sqrt(np.sum(amplitudes**2) / 2.0)
    return WaveProfile(amplitudes=amplitudes, omegas=omegas, phases=phases, ramp_s=0.0)


def draw_wind(random: Any, mean_speed: float, gusts: bool = True) -> tuple[np.ndarray, WaveProfile]:
    """Returns (mean wind (3,) in m/s, gusts: a stacked x/y/z WaveProfile).

    The direction is uniform; horizontal gusts have sigma = 0.1 U (at least 0.2 m/s), the
    vertical half that. With gusts=False the gust amplitudes are zero (same draws).
    """
    direction = random.uniform(0.0, 2.0 * math.pi)
    mean = mean_speed * np.array([math.cos(direction), math.sin(direction), 0.0])
    speed = max(mean_speed, MIN_CARRY_SPEED)
    sigma = max(GUST_INTENSITY * mean_speed, MIN_SIGMA) if gusts else 0.0
    ratios = (1.0, 1.0, VERTICAL_RATIO)
    axes = [gust_axis(random, sigma * ratio, LENGTH_SCALE, speed) for ratio in ratios]
    return mean, WaveProfile.stack(axes)
