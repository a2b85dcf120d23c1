"""The simulated-annealing engine on analytic cost functions (no Drake)."""

import math

import numpy as np
import pytest

from drake_grasp.anneal import (AnnealingParams, _biased_die, _metropolis_accepts, anneal,
                                propose)
from drake_grasp.errors import InputError


class Recorder:
    """Wraps a cost function and keeps every (x, cost) it was asked for."""

    def __init__(self, f):
        self.f, self.xs, self.costs = f, [], []

    def __call__(self, x):
        value = self.f(x)
        self.xs.append(np.array(x))
        self.costs.append(value)
        return value


def bowl(x):
    return float(np.sum((x - 0.3) ** 2))


def multimodal(center, k):
    def f(x):
        z = x - center
        return float(np.sum(4 * z**2 + 0.3 * (1 - np.cos(2 * np.pi * k * z))))
    return f


def test_table_2_defaults():
    p = AnnealingParams()
    assert (p.iterations, p.tries_per_step, p.iters_per_temperature, p.damping, p.boltzmann) == (
        70, 15, 5, 1.01, 1.0)
    assert p.variant == "solve"


def test_same_seed_same_run_and_other_seed_other_run():
    lo, hi = np.zeros(3), np.ones(3)
    a = anneal(bowl, lo, hi, np.random.default_rng(7))
    b = anneal(bowl, lo, hi, np.random.default_rng(7))
    c = anneal(bowl, lo, hi, np.random.default_rng(8))
    np.testing.assert_array_equal(a.best_x, b.best_x)
    assert a.history == b.history
    assert not np.array_equal(a.best_x, c.best_x)


@pytest.mark.parametrize("variant", ["solve", "many"])
def test_best_is_the_minimum_of_everything_evaluated(variant):
    params = AnnealingParams(variant=variant, iterations=20)
    cost = Recorder(multimodal(np.array([0.2, 0.5, 0.8]), 3))
    result = anneal(cost, np.zeros(3), np.ones(3), np.random.default_rng(0), params)
    assert result.evaluations == len(cost.costs) == 1 + 20 * params.evaluations_per_iteration
    assert result.best_cost == min(cost.costs)
    first = int(np.argmin(cost.costs))
    np.testing.assert_array_equal(result.best_x, cost.xs[first])
    assert result.initial_cost == cost.costs[0]
    bests = [r.best_cost for r in result.history]
    assert bests == sorted(bests, reverse=True) and bests[-1] == result.best_cost
    assert [r.evaluations for r in result.history] == [
        1 + i * params.evaluations_per_iteration for i in range(1, 21)]
    assert result.current_cost in cost.costs


def test_history_follows_the_cooling_schedule_and_calls_back():
    params = AnnealingParams(iterations=12, initial_temperature=0.4, damping=1.3)
    seen = []
    result = anneal(bowl, np.zeros(2), np.ones(2), np.random.default_rng(1), params,
                    callback=seen.append)
    assert tuple(seen) == result.history
    np.testing.assert_allclose([r.temperature for r in result.history],
                               0.4 / 1.3 ** np.arange(12), rtol=1e-12)
    assert [r.iteration for r in result.history] == list(range(1, 13))


def test_only_k_times_t_matters():
    # Metropolis sees exp(-ΔE / (K T)): doubling K and halving T gives the identical walk.
    f = multimodal(np.array([0.4, 0.6]), 2)
    a = anneal(f, np.zeros(2), np.ones(2), np.random.default_rng(3),
               AnnealingParams(boltzmann=1.0, initial_temperature=0.2))
    b = anneal(f, np.zeros(2), np.ones(2), np.random.default_rng(3),
               AnnealingParams(boltzmann=2.0, initial_temperature=0.1))
    np.testing.assert_array_equal(a.best_x, b.best_x)
    assert [r.current_cost for r in a.history] == [r.current_cost for r in b.history]


def test_beats_random_search_on_a_multimodal_function_at_equal_evaluations():
    center = np.array([0.2, 0.5, 0.8])
    f = multimodal(center, 3)  # 3 local minima per axis, global minimum 0 at `center`
    lo, hi = np.zeros(3), np.ones(3)
    params = AnnealingParams(initial_temperature=0.3)
    sa_hits = rs_hits = 0
    for seed in range(20):
        result = anneal(f, lo, hi, np.random.default_rng(seed), params)
        samples = np.random.default_rng(10_000 + seed).uniform(lo, hi, (result.evaluations, 3))
        sa_hits += result.best_cost < 0.05
        rs_hits += min(f(x) for x in samples) < 0.05
    assert sa_hits >= 2 * rs_hits + 5, (sa_hits, rs_hits)


def test_beats_random_search_in_seven_dimensions_with_default_parameters():
    center = np.linspace(0.2, 0.8, 7)
    f = multimodal(center, 2)
    lo, hi = np.zeros(7), np.ones(7)
    sa, rs = [], []
    for seed in range(10):
        result = anneal(f, lo, hi, np.random.default_rng(seed))
        samples = np.random.default_rng(10_000 + seed).uniform(lo, hi, (result.evaluations, 7))
        sa.append(result.best_cost)
        rs.append(min(f(x) for x in samples))
    assert np.median(sa) < 0.5 * np.median(rs), (np.median(sa), np.median(rs))


def test_every_evaluated_point_is_inside_the_bounds():
    lo = np.array([0.0, -1.0, 2.0, 0.5])
    hi = np.array([2 * np.pi, 1.0, 2.0, 0.6])  # third coordinate has zero width
    periodic = np.array([True, False, False, False])
    cost = Recorder(lambda x: float(np.sum(x)))
    anneal(cost, lo, hi, np.random.default_rng(5), AnnealingParams(step_size=3.0),
           periodic=periodic)  # steps of up to 3 ranges: many wraps and reflections
    xs = np.array(cost.xs)
    assert np.all(xs >= lo) and np.all(xs <= hi)
    assert np.all(xs[:, 2] == 2.0)
    assert xs[:, 1].std() > 0.3 and xs[:, 3].std() > 0.02  # reflection does not pin to a bound


def test_wrapping_and_reflection():
    lo, hi = np.zeros(2), np.array([2 * np.pi, 1.0])
    periodic = np.array([True, False])

    class FixedStep:  # a generator whose uniform(-1, 1) returns a chosen vector
        def __init__(self, u):
            self.u = np.asarray(u, dtype=float)

        def uniform(self, low, high, size):
            return self.u

    x = np.array([6.0, 0.9])
    y = propose(x, lo, hi, periodic, 1.0, FixedStep([0.1, 0.3]))
    np.testing.assert_allclose(y, [6.0 + 0.2 * np.pi - 2 * np.pi, 0.8])  # 0.9+0.3 → 1.2 → 0.8
    y = propose(x, lo, hi, periodic, 1.0, FixedStep([-1.0, -1.0]))
    np.testing.assert_allclose(y, [6.0, 0.1])  # wraps a full period; 0.9-1.0 → -0.1 → 0.1


def test_metropolis_rule():
    rng = np.random.default_rng(0)
    kt = 0.5
    for delta in (0.1, 0.5, 1.5):
        n = 20_000
        rate = np.mean([_metropolis_accepts(1.0, 1.0 + delta, kt, rng) for _ in range(n)])
        p = math.exp(-delta / kt)
        assert abs(rate - p) < 4 * math.sqrt(p * (1 - p) / n)
    assert all(_metropolis_accepts(1.0, 0.5, kt, rng) for _ in range(100))
    assert all(_metropolis_accepts(1.0, 1.0, kt, rng) for _ in range(100))
    assert all(_metropolis_accepts(math.inf, 3.0, kt, rng) for _ in range(100))
    assert all(_metropolis_accepts(math.inf, math.inf, kt, rng) for _ in range(100))
    assert not any(_metropolis_accepts(3.0, math.inf, kt, rng) for _ in range(100))


def test_biased_die_draws_boltzmann_weights():
    rng = np.random.default_rng(1)
    energies, kt, n = [0.0, 0.3, 1.0, math.inf], 0.4, 30_000
    counts = np.bincount([_biased_die(energies, kt, rng) for _ in range(n)], minlength=4)
    w = np.exp(-np.array(energies[:3]) / kt)
    p = np.append(w / w.sum(), 0.0)
    assert counts[3] == 0
    np.testing.assert_allclose(counts / n, p, atol=4 * math.sqrt(0.25 / n))
    all_inf = np.bincount([_biased_die([math.inf] * 3, kt, rng) for _ in range(3000)])
    assert all_inf.min() > 850  # uniform


def test_all_infinite_costs_random_walk_without_error():
    x0 = np.full(3, 0.5)
    cost = Recorder(lambda x: math.inf)
    result = anneal(cost, np.zeros(3), np.ones(3), np.random.default_rng(2), x0=x0)
    assert result.best_cost == math.inf and result.evaluations == 351
    np.testing.assert_array_equal(result.best_x, x0)
    assert all(r.accepted == 5 for r in result.history)  # ∞ → ∞ moves are taken
    assert np.linalg.norm(result.current_x - x0) > 0.1


def test_finds_a_feasible_region_and_never_leaves_it():
    def cost(x):  # feasible only for x0 > 0.7
        return float(1.0 - x[0]) if x[0] > 0.7 else math.inf

    result = anneal(cost, np.zeros(2), np.ones(2), np.random.default_rng(4),
                    x0=np.array([0.1, 0.5]))
    currents = [r.current_cost for r in result.history]
    assert math.isfinite(result.best_cost)
    first = next(i for i, c in enumerate(currents) if math.isfinite(c))
    assert all(math.isfinite(c) for c in currents[first:])


def test_should_stop_returns_the_best_so_far():
    cost = Recorder(bowl)
    result = anneal(cost, np.zeros(2), np.ones(2), np.random.default_rng(6),
                    should_stop=lambda: len(cost.costs) >= 23)
    assert result.stopped_early and result.evaluations == 23
    assert result.best_cost == min(cost.costs)
    assert result.history[-1].evaluations == 23 and result.history[-1].best_cost == min(cost.costs)


def test_keyboard_interrupt_in_the_cost_stops_like_should_stop():
    calls = []

    def cost(x):
        calls.append(bowl(x))
        if len(calls) == 40:
            raise KeyboardInterrupt
        return calls[-1]

    result = anneal(cost, np.zeros(2), np.ones(2), np.random.default_rng(6))
    assert result.stopped_early and result.evaluations == 39
    assert result.best_cost == min(calls[:39])


def test_stop_before_anything_ran():
    x0 = np.array([0.2, 0.4])
    result = anneal(bowl, np.zeros(2), np.ones(2), np.random.default_rng(0), x0=x0,
                    should_stop=lambda: True)
    assert result.stopped_early and result.evaluations == 0 and result.history == ()
    assert result.best_cost == math.inf
    np.testing.assert_array_equal(result.best_x, x0)


def test_nan_cost_is_an_error():
    with pytest.raises(InputError, match="NaN"):
        anneal(lambda x: math.nan, np.zeros(2), np.ones(2), np.random.default_rng(0))


@pytest.mark.parametrize("change", [
    {"iterations": 0}, {"iterations": 2.5}, {"iters_per_temperature": 0}, {"damping": 0.99},
    {"damping": math.nan}, {"boltzmann": 0.0}, {"initial_temperature": -1.0},
    {"step_size": math.inf}, {"variant": "fast"}, {"variant": "many", "tries_per_step": 1},
])
def test_bad_parameters(change):
    with pytest.raises(InputError):
        anneal(bowl, np.zeros(2), np.ones(2), np.random.default_rng(0),
               AnnealingParams(**change))


def test_bad_box_and_start():
    rng = np.random.default_rng(0)
    with pytest.raises(InputError):
        anneal(bowl, np.ones(2), np.zeros(2), rng)
    with pytest.raises(InputError):
        anneal(bowl, np.zeros(2), np.array([1.0, np.inf]), rng)
    with pytest.raises(InputError):
        anneal(bowl, np.zeros(2), np.ones(2), rng, x0=np.array([0.5, 2.0]))


# ------------------------------------------------------------------ the step while infeasible


def test_a_full_range_step_is_exactly_uniform_from_any_point():
    # x + U(-w, w) covers one period 2w of the reflection fold (and two of the wrap), so the
    # proposal is uniform in the box whatever x is; checked by Kolmogorov–Smirnov from the
    # bounds and from the middle.
    from scipy.stats import kstest

    lo, hi = np.array([0.0, 0.0, -0.5]), np.array([2 * np.pi, np.pi, 0.08])
    periodic = np.array([True, False, False])
    rng = np.random.default_rng(11)
    for x in (lo, hi, 0.5 * (lo + hi)):
        ys = np.array([propose(x, lo, hi, periodic, 1.0, rng) for _ in range(4000)])
        for k in range(3):
            u = (ys[:, k] - lo[k]) / (hi[k] - lo[k])
            assert kstest(u, "uniform").pvalue > 1e-3, (x, k)


def test_while_infeasible_proposals_ignore_the_current_point():
    cost = Recorder(lambda x: math.inf)
    anneal(cost, np.zeros(3), np.ones(3), np.random.default_rng(12), x0=np.full(3, 0.01))
    xs = np.array(cost.xs[1:])
    steps = np.abs(np.diff(xs, axis=0))
    assert steps.max() > 0.9  # jumps across the box, impossible with step_size 0.1
    assert abs(np.corrcoef(xs[:-1, 0], xs[1:, 0])[0, 1]) < 0.2  # no memory of the walk


def test_infeasible_step_equal_to_step_is_the_plain_walk():
    cost = Recorder(lambda x: math.inf)
    params = AnnealingParams(step_size=0.1, infeasible_step_size=0.1)
    anneal(cost, np.zeros(3), np.ones(3), np.random.default_rng(12), params)
    steps = np.abs(np.diff(np.array(cost.xs), axis=0))
    assert steps.max() <= 0.1 + 1e-12


def test_once_finite_every_proposal_is_a_local_step():
    def cost(x):  # feasible only for x0 > 0.7
        return float(1.0 - x[0]) if x[0] > 0.7 else math.inf

    rec = Recorder(cost)
    params = AnnealingParams(step_size=0.05)
    anneal(rec, np.zeros(2), np.ones(2), np.random.default_rng(4), params,
           x0=np.array([0.1, 0.5]))
    xs, costs = np.array(rec.xs), np.array(rec.costs)
    first = int(np.argmax(np.isfinite(costs)))
    assert first > 0
    for i in range(first + 1, len(xs)):  # the current point is one of the earlier ones
        nearest = np.abs(xs[first:i] - xs[i]).max(axis=1).min()
        assert nearest <= 0.05 + 1e-12, i


def test_default_start_finds_a_small_feasible_region_that_the_walk_misses():
    # feasible only in a 0.1-wide slab far from the start: uniform proposals while infeasible
    # find it in ~10 draws; a 0.1-step walk from x0 = 0.05 needs to drift 0.85 first.
    def cost(x):
        return float(abs(x[0] - 0.95)) if x[0] > 0.9 else math.inf

    found_uniform = found_walk = 0
    for seed in range(10):
        x0 = np.array([0.05, 0.5, 0.5])
        a = anneal(cost, np.zeros(3), np.ones(3), np.random.default_rng(seed),
                   AnnealingParams(iterations=6), x0=x0)
        b = anneal(cost, np.zeros(3), np.ones(3), np.random.default_rng(seed),
                   AnnealingParams(iterations=6, infeasible_step_size=0.1), x0=x0)
        found_uniform += math.isfinite(a.best_cost)
        found_walk += math.isfinite(b.best_cost)
    assert found_uniform >= 9 and found_walk <= 2, (found_uniform, found_walk)


def test_bad_infeasible_step():
    for value in (0.0, -1.0, math.nan):
        with pytest.raises(InputError, match="infeasible_step_size"):
            anneal(bowl, np.zeros(2), np.ones(2), np.random.default_rng(0),
                   AnnealingParams(infeasible_step_size=value))


class LazyCost:
    """A lazy cost (anneal's protocol): at_least from a lower bound, float() the exact value."""

    def __init__(self, value, lower, log):
        self.value, self.lower, self.log = value, lower, log
        self.resolved = False

    def at_least(self, level):
        return self.resolved and self.value >= level or self.lower >= level

    def __float__(self):
        if not self.resolved:
            self.resolved = True
            self.log.append(self.value)
        return float(self.value)


def lazy(f, rng_bound, log, always_loose=False):
    """f as lazy costs whose bounds are below the value by a random gap (sometimes none)."""
    def cost(x):
        value = f(x)
        gap = rng_bound.exponential(0.05)
        if not always_loose and rng_bound.uniform() < 0.3:
            gap = 0.0
        return LazyCost(value, value - gap, log)
    return cost


@pytest.mark.parametrize("variant", ["solve", "many"])
def test_lazy_costs_walk_exactly_as_the_exact_ones(variant):
    # the same decisions and draws: same history, best and final point; fewer exact values
    params = AnnealingParams(variant=variant, iterations=40, initial_temperature=0.05)
    f = multimodal(np.array([0.2, 0.5, 0.8]), 3)
    exact = anneal(f, np.zeros(3), np.ones(3), np.random.default_rng(3), params)
    resolved = []
    result = anneal(lazy(f, np.random.default_rng(9), resolved), np.zeros(3), np.ones(3),
                    np.random.default_rng(3), params)
    assert result.history == exact.history
    np.testing.assert_array_equal(result.best_x, exact.best_x)
    np.testing.assert_array_equal(result.current_x, exact.current_x)
    assert result.best_cost == exact.best_cost and result.evaluations == exact.evaluations
    if variant == "solve":
        assert 0 < len(resolved) < 0.8 * result.evaluations  # rejected ones mostly unresolved
    else:
        assert len(resolved) == result.evaluations  # the biased die weighs every value


def test_a_lazy_cost_is_resolved_for_a_possible_best_or_downhill_move():
    # bounds that say nothing (-inf): every value is needed, and the walk is still the same
    f = multimodal(np.array([0.4, 0.6]), 2)
    exact = anneal(f, np.zeros(2), np.ones(2), np.random.default_rng(5), AnnealingParams(iterations=10))
    resolved = []

    def cost(x):
        return LazyCost(f(x), -math.inf, resolved)

    result = anneal(cost, np.zeros(2), np.ones(2), np.random.default_rng(5), AnnealingParams(iterations=10))
    assert result.history == exact.history and len(resolved) == result.evaluations


def test_metropolis_with_a_lazy_cost_draws_and_decides_as_with_the_value():
    rng_cases = np.random.default_rng(11)
    unresolved = 0
    for _ in range(3000):
        current = float(rng_cases.normal())
        new = current + float(rng_cases.normal(scale=0.3))
        kt = float(rng_cases.uniform(0.01, 0.5))
        lower = new - float(rng_cases.exponential(0.1)) * (rng_cases.uniform() < 0.7)
        seed = int(rng_cases.integers(1 << 30))
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        cost = LazyCost(new, lower, [])
        assert _metropolis_accepts(current, cost, kt, a) == _metropolis_accepts(current, new, kt, b)
        assert a.uniform() == b.uniform()  # the same number of draws
        unresolved += not cost.resolved
    assert unresolved > 300  # some rejections needed no value
