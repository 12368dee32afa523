"""Specifications of mjland.sim.waves: JONSWAP spectrum, sea-state table, synthesis, deck motion."""

import math

import numpy as np
import pytest

from mjland.sim import waves

THREE_HOURS = 3 * 3600.0  # (s) a standard sea-state duration
SAMPLE_DT = 0.1  # (s)


def dnv_jonswap(omega: float, hs: float, tp: float, gamma: float) -> float:
    """The DNV-RP-C205 JONSWAP formula as docs/sources.md gives it, one frequency at a time."""
    wp = 2 * math.pi / tp
    s_pm = 5 / 16 * hs**2 * wp**4 * omega**-5 * math.exp(-5 / 4 * (omega / wp) ** -4)
    sigma = 0.07 if omega <= wp else 0.09
    shape = gamma ** math.exp(-((omega - wp) ** 2) / (2 * sigma**2 * wp**2))
    return (1 - 0.287 * math.log(gamma)) * s_pm * shape


def significant_height(profile: waves.WaveProfile) -> np.ndarray:
    return 4 * np.sqrt(np.sum(profile.amplitudes**2, axis=-1) / 2)


@pytest.fixture(scope="module")
def three_hour_series() -> np.ndarray:
    profile = waves.synthesize(np.random.RandomState(0), hs=3.0, tp=9.7)
    t = np.arange(0.0, THREE_HOURS, SAMPLE_DT)
    # Chunked so that the (time, component) temporaries stay small.
    return np.concatenate([profile.position(chunk) for chunk in np.array_split(t, 30)])


def test_sea_state_table_covers_wmo_codes_0_to_9_with_contiguous_heights():
    assert list(waves.SEA_STATES) == list(range(10))
    for code, state in waves.SEA_STATES.items():
        assert state.code == code
        assert state.tp_range[0] <= state.tp <= state.tp_range[1]
        if code > 0:
            assert state.hs_range[0] == waves.SEA_STATES[code - 1].hs_range[1]
            assert state.pitch_deg > waves.SEA_STATES[code - 1].pitch_deg
    assert waves.SEA_STATES[5].tp == 9.7
    assert waves.SEA_STATES[9].hs_range == (14.0, 20.0)


@pytest.mark.parametrize("peak_fraction", [0.6, 0.9, 0.97, 1.0, 1.05, 1.3, 2.5])
@pytest.mark.parametrize(
    ("hs", "tp", "gamma"), [(2.0, 8.0, 3.3), (5.0, 12.4, 1.0), (1.0, 6.0, 7.0)]
)
def test_spectrum_equals_dnv_formula(peak_fraction, hs, tp, gamma):
    omega = peak_fraction * 2 * math.pi / tp
    expected = dnv_jonswap(omega, hs, tp, gamma)
    assert waves.jonswap_spectrum(omega, hs, tp, gamma) == pytest.approx(expected, rel=1e-12)


def test_spectrum_peak_value_matches_hand_computation():
    # Hs 1 m, Tp 2 pi s (wp 1 rad/s), at the peak:
    # (1 - 0.287 ln 3.3) * 5/16 * e^-1.25 * 3.3 = 0.657344 * 0.0895328 * 3.3 = 0.194219
    assert waves.jonswap_spectrum(1.0, 1.0, 2 * math.pi) == pytest.approx(0.194219, rel=1e-5)


def test_spectrum_is_zero_for_flat_sea_and_non_positive_frequencies():
    omega = np.linspace(0.1, 3.0, 50)
    assert np.all(waves.jonswap_spectrum(omega, 0.0, 9.7) == 0.0)
    assert np.all(waves.jonswap_spectrum(np.array([-1.0, 0.0]), 3.0, 9.7) == 0.0)


def test_spectrum_gamma_dnv_applies_dnv_rule():
    omega = np.linspace(0.2, 3.0, 40)
    hs, tp = 4.0, 8.4
    explicit = waves.jonswap_spectrum(omega, hs, tp, waves.dnv_gamma(hs, tp))
    np.testing.assert_array_equal(waves.jonswap_spectrum(omega, hs, tp, "dnv"), explicit)


@pytest.mark.parametrize(("gamma", "hm0_over_hs"), [(1.0, 1.0), (3.3, 1.0012), (7.0, 0.991)])
def test_spectrum_significant_height_matches_analytic_factor(gamma, hm0_over_hs):
    hs, tp = 3.0, 9.7
    omega = np.linspace(1e-3, 40 * 2 * math.pi / tp, 200_001)
    m0 = np.trapezoid(waves.jonswap_spectrum(omega, hs, tp, gamma), omega)
    assert 4 * math.sqrt(m0) / hs == pytest.approx(hm0_over_hs, abs=1e-3)
    assert 4 * math.sqrt(m0) == pytest.approx(hs, rel=0.01)


@pytest.mark.parametrize(
    ("hs", "tp", "expected"),
    [
        (4.0, 6.0, 5.0),  # Tp/sqrt(Hs) = 3.0: steep sea
        (4.0, 7.2, 5.0),  # 3.6: boundary, still 5
        (4.0, 8.4, math.exp(5.75 - 1.15 * 4.2)),  # 4.2: exponential regime
        (4.0, 10.0, 1.0),  # 5.0: boundary, Pierson-Moskowitz
        (1.0, 12.0, 1.0),  # 12: swell
    ],
)
def test_dnv_gamma_follows_three_regimes(hs, tp, expected):
    assert waves.dnv_gamma(hs, tp) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("hs", "tp", "gamma"), [(3.0, 9.7, 3.3), (0.05, 7.5, 3.3), (10.0, 16.4, "dnv"), (2.0, 3.3, 1.0)]
)
def test_synthesized_profile_has_exactly_the_requested_significant_height(hs, tp, gamma):
    profile = waves.synthesize(np.random.RandomState(1), hs, tp, gamma)
    assert significant_height(profile) == pytest.approx(hs, rel=1e-9)


def test_synthesized_frequencies_sit_one_per_geometric_bin_over_the_band():
    tp, n = 9.7, 64
    profile = waves.synthesize(np.random.RandomState(2), 3.0, tp, n_components=n, band=(0.5, 5.0))
    edges = 2 * math.pi / tp * np.geomspace(0.5, 5.0, n + 1)
    assert np.all((edges[:-1] <= profile.omegas) & (profile.omegas < edges[1:]))
    assert np.all((profile.phases >= 0.0) & (profile.phases < 2 * math.pi))


def test_three_hour_series_has_significant_height_of_hs(three_hour_series):
    assert 4 * np.std(three_hour_series) == pytest.approx(3.0, rel=0.05)


def test_three_hour_series_does_not_repeat(three_hour_series):
    x = three_hour_series - three_hour_series.mean()
    n = len(x)
    spectrum = np.fft.rfft(x, 2 * n)
    autocorrelation = np.fft.irfft(spectrum * np.conj(spectrum))[:n]
    autocorrelation /= autocorrelation[0]
    # Lags beyond 60 s and up to half the record, where the estimate is still well averaged. An
    # equally spaced spectrum would return to 1 at its period; random-phase revivals of the ~10
    # components near the peak stay near 0.45.
    lags = slice(int(60.0 / SAMPLE_DT), n // 2)
    assert np.max(np.abs(autocorrelation[lags])) < 0.6


def test_same_seed_gives_the_same_series_and_different_seeds_differ():
    t = np.arange(0.0, 120.0, SAMPLE_DT)

    def series(seed: int) -> np.ndarray:
        return waves.synthesize(np.random.RandomState(seed), 3.0, 9.7).position(t)

    np.testing.assert_array_equal(series(7), series(7))
    assert not np.allclose(series(7), series(8))


def test_flat_sea_advances_the_rng_like_any_other_sea():
    calm, rough = np.random.RandomState(3), np.random.RandomState(3)
    flat = waves.synthesize(calm, 0.0, 7.5)
    waves.synthesize(rough, 6.0, 12.4)
    assert np.all(flat.amplitudes == 0.0)
    assert calm.uniform() == rough.uniform()


@pytest.mark.parametrize("ramp_s", [0.0, 5.0])
def test_velocity_is_the_derivative_of_position_including_the_ramp(ramp_s):
    profile = waves.synthesize(np.random.RandomState(4), 4.0, 9.7, ramp_s=ramp_s)
    t = np.concatenate([np.linspace(0.01, 4.99, 40), np.linspace(5.01, 60.0, 40)])
    h = 1e-5  # (s) central-difference step: truncation and round-off both below 1e-8 m/s
    finite_difference = (profile.position(t + h) - profile.position(t - h)) / (2 * h)
    np.testing.assert_allclose(profile.velocity(t), finite_difference, rtol=0, atol=1e-6)


def test_ramp_starts_the_deck_at_rest_and_releases_it_after_ramp_s():
    profile = waves.synthesize(np.random.RandomState(5), 4.0, 9.7, ramp_s=5.0)
    assert profile.position(0.0) == 0.0
    assert profile.velocity(0.0) == 0.0
    unramped = waves.WaveProfile(profile.amplitudes, profile.omegas, profile.phases, ramp_s=0.0)
    t = np.linspace(5.0, 30.0, 20)
    np.testing.assert_allclose(profile.position(t), unramped.position(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(profile.velocity(t), unramped.velocity(t), rtol=0, atol=1e-12)


def test_stacked_profile_at_per_world_times_equals_each_profile_alone():
    profiles = [
        waves.synthesize(np.random.RandomState(seed), hs, tp)
        for seed, hs, tp in [(10, 1.0, 7.5), (11, 3.0, 9.7), (12, 5.0, 12.4)]
    ]
    stacked = waves.WaveProfile.stack(profiles)
    times = np.array([0.3, 7.1, 100.2])
    assert stacked.amplitudes.shape == (3, 128)
    for method in ("position", "velocity"):
        per_world = getattr(stacked, method)(times)
        alone = [getattr(p, method)(t) for p, t in zip(profiles, times, strict=True)]
        np.testing.assert_allclose(per_world, alone, rtol=0, atol=1e-12)
        at_one_time = getattr(stacked, method)(7.1)
        np.testing.assert_allclose(at_one_time, [getattr(p, method)(7.1) for p in profiles])


def test_time_axis_broadcasts_over_worlds_and_mismatch_is_explained():
    profiles = [waves.synthesize(np.random.RandomState(s), 2.0, 8.8) for s in (20, 21)]
    stacked = waves.WaveProfile.stack(profiles)
    t = np.linspace(0.0, 20.0, 11)
    assert profiles[0].position(t).shape == (11,)
    series = stacked.position(t[:, None])
    assert series.shape == (11, 2)
    np.testing.assert_allclose(series[:, 1], profiles[1].position(t), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="do not broadcast"):
        stacked.position(t)


def test_draw_sea_state_by_default_draws_codes_0_to_6_and_hs_within_the_code_range():
    random = np.random.RandomState(6)
    draws = [waves.draw_sea_state(random) for _ in range(2000)]
    assert {code for code, _, _ in draws} == set(range(7))
    for code, hs, tp in draws:
        low, high = waves.SEA_STATES[code].hs_range
        assert low <= hs <= high
        assert tp == waves.SEA_STATES[code].tp


def test_draw_sea_state_honours_overrides_and_draws_the_same_amount():
    plain, overridden = np.random.RandomState(7), np.random.RandomState(7)
    waves.draw_sea_state(plain)
    assert waves.draw_sea_state(overridden, sea_state=8, hs=10.5, tp=15.0) == (8, 10.5, 15.0)
    assert plain.uniform() == overridden.uniform()
    code, hs, _ = waves.draw_sea_state(np.random.RandomState(8), sea_state=5)
    assert code == 5 and 2.5 <= hs <= 4.0
    assert waves.draw_sea_state(np.random.RandomState(9), hs=5.0)[0] == 6


@pytest.mark.parametrize("bad_code", [-1, 10, 2.5, "3", True])
def test_draw_sea_state_rejects_unknown_codes_listing_valid_ones(bad_code):
    with pytest.raises(ValueError, match="valid WMO codes are the integers 0, 1, 2"):
        waves.draw_sea_state(np.random.RandomState(0), sea_state=bad_code)


@pytest.mark.parametrize(("hs", "tp"), [(-0.1, None), (None, 0.0), (float("nan"), None)])
def test_draw_sea_state_rejects_non_physical_height_or_period(hs, tp):
    with pytest.raises(ValueError, match="must be finite"):
        waves.draw_sea_state(np.random.RandomState(0), sea_state=3, hs=hs, tp=tp)


@pytest.mark.parametrize("code", range(1, 10))
def test_deck_motion_significant_angles_match_the_table_at_mid_range(code):
    state = waves.SEA_STATES[code]
    hs = sum(state.hs_range) / 2
    motion = waves.deck_motion(np.random.RandomState(code), code, hs, state.tp, n_components=32)
    assert significant_height(motion["heave"]) == pytest.approx(hs, rel=1e-9)
    for axis, table_deg in (("pitch", state.pitch_deg), ("roll", state.roll_deg)):
        significant_amplitude = significant_height(motion[axis]) / 2
        assert significant_amplitude == pytest.approx(math.radians(table_deg), rel=1e-9)


def test_deck_motion_angles_grow_linearly_with_hs_inside_a_code():
    low = waves.deck_motion(np.random.RandomState(0), 6, 4.0, 12.4)
    high = waves.deck_motion(np.random.RandomState(0), 6, 6.0, 12.4)
    ratio = significant_height(high["pitch"]) / significant_height(low["pitch"])
    assert ratio == pytest.approx(1.5, rel=1e-9)


def test_deck_motion_draws_heave_then_pitch_then_roll_with_independent_phases():
    motion = waves.deck_motion(np.random.RandomState(30), 5, 3.0, 9.7, gamma="dnv")
    replay = np.random.RandomState(30)
    gamma = waves.dnv_gamma(3.0, 9.7)
    for axis in ("heave", "pitch", "roll"):
        alone = waves.synthesize(replay, 1.0, 9.7, gamma)
        np.testing.assert_array_equal(motion[axis].phases, alone.phases)
        np.testing.assert_allclose(
            motion[axis].amplitudes / motion[axis].amplitudes.sum(),
            alone.amplitudes / alone.amplitudes.sum(),
        )
    assert not np.allclose(motion["pitch"].phases, motion["roll"].phases)


def test_deck_motion_on_a_glassy_sea_is_still():
    motion = waves.deck_motion(np.random.RandomState(0), 0, 0.0, 7.5)
    for profile in motion.values():
        assert np.all(profile.amplitudes == 0.0)


def test_running_waves_match_the_closed_form_over_a_long_episode():
    random = np.random.RandomState(3)
    profiles = [waves.synthesize(random, 3.0, 9.7) for _ in range(2)]
    dt = 0.01
    running = waves.RunningWaves(num_worlds=2, num_series=1, num_components=128, dt=dt)
    for world, profile in enumerate(profiles):
        running.set(world, waves.WaveProfile.stack([profile]))
    time = np.zeros(2)
    worst = 0.0
    for _ in range(6000):  # 60 s of 0.01 s steps, as the physics advances them
        position, velocity = running.position_and_velocity(time)
        for world, profile in enumerate(profiles):
            exact_position, exact_velocity = profile.position_and_velocity(time[world])
            worst = max(worst, abs(position[world, 0] - exact_position))
            worst = max(worst, abs(velocity[world, 0] - exact_velocity))
        time = time + dt
    assert worst < 1e-9


def test_running_waves_recompute_a_world_whose_clock_jumped():
    profile = waves.synthesize(np.random.RandomState(4), 2.0, 8.8)
    running = waves.RunningWaves(num_worlds=1, num_series=1, num_components=128, dt=0.01)
    running.set(0, waves.WaveProfile.stack([profile]))
    running.position_and_velocity(np.array([0.0]))
    position, _ = running.position_and_velocity(np.array([42.0]))  # a reset or a skip
    assert position[0, 0] == pytest.approx(float(profile.position(42.0)), abs=1e-12)
