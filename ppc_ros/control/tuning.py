"""Evolutionary programming (paper Algorithm 2) and its use to tune the EPKC gains.

:func:`tune_gains` applies it to (k̂x, k̂y, k̂θ), searching log10 of the gains, with
fitness = Σ over references of the weighted ISE of a closed-loop run (plant + controller,
:mod:`ppc_ros.control.closed_loop`).

Details: docs/controller.md, "Code notes".
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ppc_ros.control.closed_loop import run_tracking, weighted_ise
from ppc_ros.control.reference import ReferenceTrajectory
from ppc_ros.control.settings import ControllerSettings
from ppc_ros.errors import ConfigError
from ppc_ros.model import VehicleParams
from ppc_ros.settings import check, setting

__all__ = [
    'EvolutionSettings',
    'EvolutionResult',
    'evolve',
    'random_search',
    'TrackingFitness',
    'GainTuningResult',
    'tune_gains',
    'DEFAULT_GAIN_BOUNDS',
]

#: (lower, upper) of (k̂x, k̂y, k̂θ): 1/s, rad/m², rad/m.
DEFAULT_GAIN_BOUNDS = ((0.3, 10.0), (1.0, 300.0), (0.1, 30.0))

ProgressCallback = Callable[[int, float, int], None]


@dataclass(frozen=True)
class EvolutionSettings:
    """Settings of :func:`evolve` (each declared once; errors name ``EvolutionSettings.<field>``).

    ``ppc-tune`` sets population, generations, tournament_size, stagnation_generations and
    seed from its flags (with its own defaults); docs/controller.md has the table.
    """

    population: int = setting(12, 'μ: parents per generation (and offspring per generation)',
                              low=2, high=10_000)
    generations: int = setting(20, 'maximum number of generations after the initial population',
                               low=0, high=1_000_000)
    tournament_size: int = setting(5, 'q: opponents per individual in the selection tournaments',
                                   low=1, high=10_000)
    initial_step: float = setting(0.2, 'initial σ as a fraction of each box side', low=0.0,
                                  high=1.0, low_open=True)
    min_step: float = setting(1e-5, 'floor of σ as a fraction of each box side', low=0.0,
                              high=1.0)
    stagnation_generations: int = setting(8, 'stop after this many generations without '
                                          'improvement (0 = never)', low=0, high=1_000_000)
    stagnation_tolerance: float = setting(1e-4, 'relative improvement of the best fitness that '
                                          'counts as one', low=0.0, high=1.0)
    seed: int = setting(0, 'random seed (numpy.random.default_rng)', low=0, high=2**63 - 1)

    def __post_init__(self) -> None:
        check(self)

    @property
    def max_evaluations(self) -> int:
        """Fitness evaluations of a run that goes all ``generations``: μ·(1 + generations)."""
        return self.population * (1 + self.generations)


@dataclass(frozen=True)
class EvolutionResult:
    """Outcome of :func:`evolve` or :func:`random_search`.

    Attributes:
        best: best point found (n,).
        best_fitness: its fitness.
        evaluations: number of fitness calls.
        generations: generations run (random search: 0).
        stop_reason: 'generations', 'stagnation' or 'evaluations'.
        history: best fitness after the initial population and after each generation.
        seed: the seed used.

    """

    best: NDArray[np.float64]
    best_fitness: float
    evaluations: int
    generations: int
    stop_reason: str
    history: list[float] = field(default_factory=list)
    seed: int = 0


def _bounds(lower: ArrayLike, upper: ArrayLike) -> tuple[NDArray, NDArray]:
    lo = np.asarray(lower, dtype=np.float64).reshape(-1)
    hi = np.asarray(upper, dtype=np.float64).reshape(-1)
    if lo.shape != hi.shape or lo.size == 0 or not np.all(np.isfinite(lo)) or not np.all(
            np.isfinite(hi)) or not np.all(hi > lo):
        raise ConfigError(f'bounds: need finite lower < upper of equal length, got {lo}, {hi}')
    return lo, hi


def _evaluate(fitness: Callable[[NDArray], float], x: NDArray) -> float:
    value = float(fitness(x.copy()))
    return value if math.isfinite(value) else math.inf


def _reflect(u: NDArray) -> NDArray:
    """Fold coordinates back into [0, 1] (mirror at the faces, period 2)."""
    u = np.mod(u, 2.0)
    return np.where(u > 1.0, 2.0 - u, u)


def evolve(
    fitness: Callable[[NDArray[np.float64]], float],
    lower: ArrayLike,
    upper: ArrayLike,
    settings: EvolutionSettings | None = None,
    initial: Sequence[ArrayLike] = (),
    progress: ProgressCallback | None = None,
) -> EvolutionResult:
    """Minimise ``fitness`` over the box [lower, upper] by evolutionary programming.

    Args:
        fitness: maps a point (n,) to a float (NaN/inf count as +inf).
        lower, upper: box bounds (n,).
        settings: :class:`EvolutionSettings`.
        initial: points to put in the initial population (clipped to the box); the rest of
            it is drawn uniformly.
        progress: called as ``progress(generation, best_fitness, evaluations)`` after the
            initial population (generation 0) and after every generation.

    """
    s = settings if settings is not None else EvolutionSettings()
    lo, hi = _bounds(lower, upper)
    n = lo.size
    span = hi - lo
    rng = np.random.default_rng(s.seed)
    mu = s.population
    tau_global = 1.0 / math.sqrt(2.0 * n)
    tau_local = 1.0 / math.sqrt(2.0 * math.sqrt(n))

    u = rng.uniform(0.0, 1.0, size=(mu, n))
    for i, x0 in enumerate(list(initial)[:mu]):
        u[i] = np.clip((np.asarray(x0, dtype=np.float64) - lo) / span, 0.0, 1.0)
    sigma = np.full((mu, n), s.initial_step)
    f = np.array([_evaluate(fitness, lo + span * ui) for ui in u])
    evaluations = mu
    best = float(f.min())
    history = [best]
    if progress is not None:
        progress(0, best, evaluations)
    stale = 0
    stop_reason = 'generations'
    generation = 0
    q = min(s.tournament_size, 2 * mu - 1)
    while generation < s.generations:
        generation += 1
        g = rng.standard_normal((mu, 1))
        sig_child = np.maximum(
            s.min_step, sigma * np.exp(tau_global * g + tau_local * rng.standard_normal((mu, n))))
        u_child = _reflect(u + sig_child * rng.standard_normal((mu, n)))
        f_child = np.array([_evaluate(fitness, lo + span * ui) for ui in u_child])
        evaluations += mu
        u_all = np.vstack([u, u_child])
        s_all = np.vstack([sigma, sig_child])
        f_all = np.concatenate([f, f_child])
        wins = np.empty(2 * mu)
        for i in range(2 * mu):
            others = rng.choice(2 * mu - 1, size=q, replace=False)
            others = others + (others >= i)
            wins[i] = np.count_nonzero(f_all[i] <= f_all[others])
        order = np.lexsort((f_all, -wins))[:mu]
        u, sigma, f = u_all[order], s_all[order], f_all[order]
        new_best = float(f.min())
        improved = new_best < best - s.stagnation_tolerance * abs(best)
        best = min(best, new_best)
        history.append(best)
        if progress is not None:
            progress(generation, best, evaluations)
        stale = 0 if improved else stale + 1
        if s.stagnation_generations and stale >= s.stagnation_generations:
            stop_reason = 'stagnation'
            break
    i_best = int(np.argmin(f))
    return EvolutionResult(lo + span * u[i_best], float(f[i_best]), evaluations, generation,
                           stop_reason, history, s.seed)


def random_search(
    fitness: Callable[[NDArray[np.float64]], float],
    lower: ArrayLike,
    upper: ArrayLike,
    evaluations: int,
    seed: int = 0,
) -> EvolutionResult:
    """Baseline: the best of ``evaluations`` points drawn uniformly in the box."""
    lo, hi = _bounds(lower, upper)
    if evaluations < 1:
        raise ConfigError(f'random_search.evaluations: must be >= 1, got {evaluations!r}')
    rng = np.random.default_rng(seed)
    best_x, best_f = None, math.inf
    history = []
    for _ in range(evaluations):
        x = lo + (hi - lo) * rng.uniform(0.0, 1.0, size=lo.size)
        fx = _evaluate(fitness, x)
        if best_x is None or fx < best_f:
            best_x, best_f = x, fx
        history.append(best_f)
    return EvolutionResult(best_x, best_f, evaluations, 0, 'evaluations', history, seed)


class TrackingFitness:
    """Fitness of kinematic gains: Σ_refs weighted ISE of a closed-loop tracking run.

    Calling it with (k̂x, k̂y, k̂θ) runs :func:`run_tracking` on every reference with
    ``settings.with_gains(gains)`` and sums :func:`weighted_ise` (inf if a run diverges).
    """

    def __init__(
        self,
        references: Sequence[ReferenceTrajectory],
        settings: ControllerSettings | None = None,
        weights: Sequence[float] = (1.0, 1.0, 0.25),
        disturbance=None,
        plant_params: VehicleParams | None = None,
        nominal: VehicleParams | None = None,
    ) -> None:
        if not references:
            raise ConfigError('TrackingFitness.references: needs at least one reference')
        self.references = list(references)
        self.settings = settings if settings is not None else ControllerSettings()
        self.weights = tuple(float(w) for w in weights)
        self.disturbance = disturbance
        self.plant_params = plant_params
        self.nominal = nominal
        self.evaluations = 0

    def per_reference(self, gains: ArrayLike) -> list[float]:
        """Weighted ISE of each reference with these gains."""
        s = self.settings.with_gains(gains)
        return [weighted_ise(run_tracking(ref, s, self.nominal, self.plant_params,
                                          self.disturbance), self.weights)
                for ref in self.references]

    def __call__(self, gains: ArrayLike) -> float:
        """Total weighted ISE (inf for diverged runs or gains the settings reject)."""
        self.evaluations += 1
        try:
            return float(sum(self.per_reference(gains)))
        except ConfigError:
            return math.inf


@dataclass(frozen=True)
class GainTuningResult:
    """Outcome of :func:`tune_gains`: gains, ISE before/after, the EP record."""

    gains: tuple[float, float, float]
    initial_gains: tuple[float, float, float]
    ise_before: float
    ise_after: float
    evolution: EvolutionResult


def tune_gains(
    fitness: TrackingFitness,
    evolution: EvolutionSettings | None = None,
    bounds: Sequence[tuple[float, float]] = DEFAULT_GAIN_BOUNDS,
    progress: ProgressCallback | None = None,
) -> GainTuningResult:
    """EP over log10(k̂x, k̂y, k̂θ) within ``bounds``, seeded with the current gains.

    The current gains (``fitness.settings``) join the initial population, so with the
    elitist selection the result is never worse than them on this fitness.
    """
    lo = np.log10([b[0] for b in bounds])
    hi = np.log10([b[1] for b in bounds])
    start = fitness.settings.gains
    start_in_box = np.clip(np.log10(start), lo, hi)

    def log_fitness(z: NDArray[np.float64]) -> float:
        return fitness(10.0**z)

    ise_before = fitness(np.asarray(start))
    result = evolve(log_fitness, lo, hi, evolution, initial=[start_in_box], progress=progress)
    gains = tuple(float(g) for g in 10.0**result.best)
    return GainTuningResult(gains, tuple(float(g) for g in start), ise_before,
                            result.best_fitness, result)
