"""Evolutionary programming (Algorithm 2) on functions with known optima.

EP is compared with random search at equal evaluations; reproducibility, bounds, stopping
and the gain-tuning wrapper are checked too.
"""

import math

import numpy as np
import pytest

from ppc_ros.control import ControllerSettings
from ppc_ros.control.trajectories import reference_profile
from ppc_ros.control.tuning import (
    EvolutionSettings,
    TrackingFitness,
    evolve,
    random_search,
    tune_gains,
)
from ppc_ros.errors import ConfigError

OPT = np.array([1.5, -2.0, 0.7])


def sphere(x):
    return float(np.sum((x - OPT) ** 2))


def rastrigin(x):
    z = x - OPT
    return float(10 * z.size + np.sum(z * z - 10 * np.cos(2 * math.pi * z)))


LO, HI = -5.12 * np.ones(3), 5.12 * np.ones(3)


SETTINGS = dict(population=20, generations=60, tournament_size=5, stagnation_generations=0)


def compare(fn, seeds=range(5)):
    pairs = []
    for seed in seeds:
        ep = evolve(fn, LO, HI, EvolutionSettings(seed=seed, **SETTINGS))
        rs = random_search(fn, LO, HI, ep.evaluations, seed=seed)
        assert rs.evaluations == ep.evaluations == 20 * 61
        pairs.append((ep, rs))
    return pairs


def test_ep_finds_sphere_optimum_and_beats_random_search():
    pairs = compare(sphere)
    for ep, rs in pairs:
        assert np.max(np.abs(ep.best - OPT)) <= 0.01
        assert ep.best_fitness < 1e-3 * rs.best_fitness


def test_ep_beats_random_search_on_rastrigin():
    """Multimodal, local minima 1 apart: EP wins on every seed and by ~7x in the median.

    Measured: EP median 1.0 vs random 7.2; the global optimum is located (within 0.05) in
    some runs, classic EP being a rather local searcher.
    """
    pairs = compare(rastrigin)
    ep_best = [ep.best_fitness for ep, _ in pairs]
    rs_best = [rs.best_fitness for _, rs in pairs]
    assert all(e < r for e, r in zip(ep_best, rs_best, strict=True))
    assert np.median(ep_best) < 0.3 * np.median(rs_best), (ep_best, rs_best)
    assert any(np.max(np.abs(ep.best - OPT)) <= 0.05 for ep, _ in pairs)


def test_same_seed_same_result_and_history_is_monotone():
    s = EvolutionSettings(population=8, generations=15, seed=42)
    a = evolve(rastrigin, LO, HI, s)
    b = evolve(rastrigin, LO, HI, s)
    c = evolve(rastrigin, LO, HI, EvolutionSettings(population=8, generations=15, seed=43))
    np.testing.assert_array_equal(a.best, b.best)
    assert a.history == b.history
    assert not np.array_equal(a.best, c.best)
    assert all(h1 <= h0 for h0, h1 in zip(a.history, a.history[1:], strict=False))


def test_points_stay_in_bounds_and_initial_point_is_kept():
    lo, hi = np.array([0.0, 10.0]), np.array([1.0, 20.0])
    seen = []

    def f(x):
        seen.append(x.copy())
        return float(np.sum((x - np.array([2.0, 5.0])) ** 2))  # optimum outside: at a corner

    r = evolve(f, lo, hi, EvolutionSettings(population=6, generations=20, seed=1),
               initial=[(1.0, 10.0)])
    seen = np.array(seen)
    assert np.all(seen >= lo) and np.all(seen <= hi)
    np.testing.assert_array_equal(seen[0], [1.0, 10.0])
    np.testing.assert_allclose(r.best, [1.0, 10.0])


def test_stops_on_stagnation():
    r = evolve(lambda x: 1.0, [0.0], [1.0],
               EvolutionSettings(population=4, generations=100, stagnation_generations=3))
    assert r.stop_reason == 'stagnation' and r.generations == 3
    assert r.evaluations == 4 * 4


def test_nan_fitness_counts_as_worst():
    r = evolve(lambda x: math.nan if x[0] < 0.5 else x[0], [0.0], [1.0],
               EvolutionSettings(population=6, generations=10, seed=3))
    assert r.best[0] >= 0.5 and math.isfinite(r.best_fitness)


def test_settings_validation():
    with pytest.raises(ConfigError, match='population'):
        EvolutionSettings(population=1)
    with pytest.raises(ConfigError, match='initial_step'):
        EvolutionSettings(initial_step=0.0)
    with pytest.raises(ConfigError, match='bounds'):
        evolve(sphere, [0.0, 1.0], [1.0, 0.5])


def test_tune_gains_never_worse_than_start_and_reproducible():
    fit = TrackingFitness([reference_profile('circle')], ControllerSettings())
    evo = EvolutionSettings(population=3, generations=2, seed=5)
    a = tune_gains(fit, evo)
    b = tune_gains(TrackingFitness([reference_profile('circle')], ControllerSettings()), evo)
    assert a.gains == b.gains
    assert a.ise_after <= a.ise_before
    assert a.initial_gains == ControllerSettings().gains
    assert fit(np.array(a.gains)) == pytest.approx(a.ise_after, rel=1e-12)
