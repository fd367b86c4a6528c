"""[optimizer] init: the key, the initial population Search draws around starts, every optimizer seeing it,
and the routes it finds where a uniform start does not."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

import curveplan
from curveplan.run import problem_for, run_one, run_optimizer
from curveplan.search import START_SPREAD, Budget, Search
from curveplan.shortest_path import shortest_path
from curveplan.warm_start import repair, start_paths, starts

BASE = {"scenario": {"name": "demo/five-obstacles"}, "optimizer": {"name": "gwo", "seed": 0}}


def test_init_is_random_by_default_and_resolved() -> None:
    config = curveplan.load_config(BASE)
    assert config.optimizers[0].init == "random"
    assert config.resolved["optimizer"][0]["init"] == "random"
    warm = curveplan.load_config({**BASE, "optimizer": {"name": "gwo", "init": "shortest-path", "init_share": 0.25}})
    assert warm.resolved["optimizer"][0]["init"] == "shortest-path"
    assert warm.resolved["optimizer"][0]["init_share"] == 0.25
    again = curveplan.load_config({**BASE, "optimizer": warm.resolved["optimizer"]}).optimizers[0]
    assert (again.init, again.init_share) == ("shortest-path", 0.25)


@pytest.mark.parametrize("table, key", [({"init": "shortest"}, r"optimizer\[1\]\.init"),
                                         ({"init": 3}, r"optimizer\[1\]\.init"),
                                         ({"init_share": 0.0}, r"optimizer\[1\]\.init_share"),
                                         ({"init_share": 1.5}, r"optimizer\[1\]\.init_share")])
def test_bad_init_names_the_key(table, key) -> None:
    config = {**BASE, "optimizer": [{"name": "gwo"}, {"name": "de", **table}]}
    with pytest.raises(curveplan.ConfigError, match=key):
        curveplan.load_config(config)


def _search(starts, share, population=2000) -> Search:
    lower, upper = np.zeros(3), np.array([1.0, 10.0, 100.0])
    return Search(lambda X: (np.zeros(len(X)), np.zeros(len(X), bool)), lower, upper, Budget(population, 1),
                  starts=starts, start_share=share)


def test_the_initial_population_around_starts() -> None:
    starts = np.array([[0.2, 5.0, 50.0], [0.9, 1.0, 99.9]])
    search = _search(starts, 0.5)
    X = search.initial_population(np.random.default_rng(3))
    assert X.shape == (2000, 3)
    np.testing.assert_array_equal(X[:2], starts)  # each start once as it is
    assert np.all(X >= search.lower) and np.all(X <= search.upper)
    span = search.upper - search.lower
    for r, start in enumerate(starts):
        near = X[r:1000:2]  # row i of the first half goes to start i mod 2
        inside = np.all(np.abs(near - start) < 3 * START_SPREAD * span, axis=1)  # clipping aside
        assert inside.mean() > 0.98
    first = X[2:1000:2]  # around starts[0], far from the bounds: unclipped normal steps
    std = (first - starts[0]).std(axis=0) / span
    np.testing.assert_allclose(std, START_SPREAD, rtol=0.1)
    rest = X[1000:]  # uniform: mean 1/2, variance 1/12 of the range, within 4 standard errors
    u = (rest - search.lower) / span
    assert np.all(np.abs(u.mean(axis=0) - 0.5) < 4 * np.sqrt(1 / 12 / 1000))
    np.testing.assert_array_equal(search.initial_population(np.random.default_rng(3)), X)  # same seed, same draw


def test_no_starts_means_uniform_and_a_small_share_keeps_the_first_starts() -> None:
    rng = np.random.default_rng(0)
    assert np.array_equal(_search(None, 0.5, 10).initial_population(rng),
                          _search(np.empty((0, 3)), 0.5, 10).initial_population(np.random.default_rng(0)))
    starts = np.array([[0.1, 1.0, 1.0], [0.2, 2.0, 2.0], [0.3, 3.0, 3.0]])
    X = _search(starts, 0.1, 20).initial_population(rng)
    np.testing.assert_array_equal(X[:2], starts[:2])


OPTIMIZERS = ["ga", "gwo", "hybrid", "de", "random"]


@pytest.fixture(scope="module")
def circles() -> curveplan.Config:
    """demo/circles with a warm-started spec of each of OPTIMIZERS, in that order: one problem and one warm
    start for all (computing the starts is most of the cost; their xdist group keeps the tests on one worker)."""
    return curveplan.load_config({"scenario": {"name": "demo/circles"}, "path": {"samples": 101},
                                  "optimizer": [{"name": name, "population": 20, "iterations": 2,
                                                 "init": "shortest-path", "seed": 1} for name in OPTIMIZERS]})


@pytest.mark.xdist_group("circles")
@pytest.mark.parametrize("optimizer", OPTIMIZERS)
def test_every_optimizer_draws_around_the_warm_starts(optimizer, circles, monkeypatch) -> None:
    problem = problem_for(circles)
    found = starts(problem)
    first = []
    evaluate = Search.evaluate

    def recording(self, X):
        if not first:
            first.append(np.array(X))
        return evaluate(self, X)

    monkeypatch.setattr(Search, "evaluate", recording)
    run_optimizer(problem, circles.optimizers[OPTIMIZERS.index(optimizer)])
    span = problem.upper - problem.lower
    # the GA evaluates its 10-bit codes: within half a code step of each start that has a row (init_share 0.5 of
    # 20 rows: the first ten starts, the collision-free ones first, shortest first)
    used = found[: min(len(found), 10)]
    assert len(used) == 10
    gap = np.abs(first[0][:, None, :] - used[None]).max(axis=2).min(axis=0)
    assert np.all(gap <= span.max() / (2**10 - 1))


def _verified_lengths(runs) -> list[float]:
    return [route["length"] for route in map(curveplan.RunResult.verified_route, runs) if route]


def _staggered(init: str) -> dict:
    """A 6-point B-spline through demo/staggered-walls, GWO's and DE's ten seeds at population 40 and 40
    iterations from *init*."""
    return {"scenario": {"name": "demo/staggered-walls"},
            "path": {"family": "bspline", "control_points": 6, "samples": 300},
            "optimizer": [{"name": name, "population": 40, "iterations": 40, "seed": s, "init": init,
                           "label": f"{name}-s{s}"} for name in ("gwo", "de") for s in range(10)]}


@pytest.fixture(scope="module")
def staggered() -> dict[str, curveplan.Config]:
    """:func:`_staggered`'s configs by init: both optimizers' tests run on one problem, so the warm start
    (most of their cost) is computed once per worker (their xdist group keeps them on one)."""
    return {init: curveplan.load_config(_staggered(init)) for init in ("shortest-path", "random")}


@pytest.mark.slow
@pytest.mark.xdist_group("staggered")
@pytest.mark.parametrize("optimizer", ["gwo", "de"])
def test_staggered_walls_are_passed_from_the_shortest_paths_not_from_uniform_starts(optimizer, staggered) -> None:
    """A 6-point B-spline through three staggered walls at population 40 and 40 iterations: every seed of 10
    finds a verified route from the shortest path's fits, at most 2 from uniform initial populations. (300
    samples instead of the default 700 and 40 iterations instead of 100: the same outcome, measured 10 and 0
    for both optimizers at each, the warm routes' median 1.2% above the bound at 40 iterations and 1.1% at
    100, for about a third of the time.) Only under ``pytest -m slow`` (some 14 s of CPU for GWO, 8 more for
    DE, most of it the B-spline's warm start): the draw around the starts is tested above for every optimizer,
    verified routes from them close to the bound in the combination-1 test below (DE) and in
    test_wrap.py's curve-two-lines test (GWO); that uniform starts fail here is a property of the scene,
    measured in docs/warm-start.md."""
    def lengths(init: str) -> list[float]:
        config = staggered[init]
        return _verified_lengths(run_one(config, spec) for spec in config.optimizers if spec.name == optimizer)

    warm, cold = lengths("shortest-path"), lengths("random")
    assert len(warm) == 10 and len(cold) <= 2
    bound = shortest_path(staggered["random"].scenario).length
    assert np.median(warm) < 1.05 * bound


def test_polish_follows_init_unless_given() -> None:
    """``polish`` is on by default exactly with the warm start, and an explicit value wins either way."""
    specs = curveplan.load_config({**BASE, "optimizer": [
        {"name": "gwo", "label": "warm", "init": "shortest-path"}, {"name": "gwo", "label": "cold"},
        {"name": "gwo", "label": "warm-plain", "init": "shortest-path", "polish": False},
        {"name": "gwo", "label": "cold-polished", "polish": True}]}).optimizers
    assert [s.polish for s in specs] == [True, False, False, True]


def _combination_1(constraint: str) -> curveplan.RouteProblem:
    return curveplan.build_problem({"scenario": {"name": "paper/combination-1"}, "path": {"samples": 300},
                                    "objective": {"constraint": constraint},
                                    "optimizer": {"name": "gwo", "init": "shortest-path"}})


@pytest.mark.xdist_group("combination-1")
def test_colliding_fits_are_moved_out_of_the_obstacles(shared_fits) -> None:
    """Among the paper's combination-1 obstacles the cubic Bezier cannot follow the shortest polylines: every
    least-squares fit collides. The repaired fits include collision-free ones, verified, all within the
    bounds; under the death penalty (a flat fitness) the repair finds the same starts, its measure being the
    violations' own. From the starts (the repaired fits and wraps) DE ends in the basin of the family's best
    route, 2.05% above the bound (docs/warm-start.md; from the unrepaired fits, as from uniform starts, the
    median over 100 seeds was 3.3%)."""
    problem = _combination_1("graded")
    fits = np.array([shared_fits(problem.family, p.polyline) for p in start_paths(problem)])
    assert not problem.evaluate(fits).feasible.any()
    repaired = np.array([repair(problem, x) for x in fits])
    ev = problem.evaluate(repaired, verify=True)
    assert ev.feasible.any() and np.all(ev.verified[ev.feasible])
    assert np.all((repaired >= problem.lower) & (repaired <= problem.upper))
    np.testing.assert_array_equal(starts(_combination_1("death")), starts(problem))
    specs = curveplan.load_config({"scenario": {"name": "paper/combination-1"}, "optimizer": [
        {"name": "de", "population": 40, "iterations": 100, "seed": s, "init": "shortest-path", "label": f"s{s}"}
        for s in range(3)]}).optimizers
    for spec in specs:
        result, _ = run_optimizer(problem, spec)
        assert problem.evaluate(result.x, verify=True).verified[0]
        assert 1.0 / result.fun < 1.025 * problem.lower_bound


def test_a_free_fit_is_kept_as_it_is() -> None:
    problem = curveplan.build_problem({**BASE, "path": {"samples": 300}})
    X = np.random.default_rng(0).uniform(problem.lower, problem.upper, (200, problem.n_var))
    free = X[np.flatnonzero(problem.evaluate(X).feasible)[0]]
    np.testing.assert_array_equal(repair(problem, free), free)


def test_the_repairs_together_are_the_repairs_one_by_one() -> None:
    """warm_start's repairs of colliding fits advanced together give, fit for fit and evaluation for
    evaluation, what scipy's bounded Nelder-Mead gives one fit after the other within the same budget (each
    fit min(30, what the earlier ones left), stopped at its first violation-free point): paper/combination-2's
    fits, some repaired in a few evaluations, some not within theirs, and the last ones left as they are."""
    from scipy.optimize import minimize

    from curveplan import warm_start
    from curveplan.polish import initial_simplex

    problem = curveplan.build_problem({"scenario": {"name": "paper/combination-2"},
                                       "optimizer": {"name": "gwo", "init": "shortest-path"}})
    fits = warm_start.fit_all(problem.family, [p.polyline for p in start_paths(problem)], evaluations=0)
    ev = problem.evaluate(fits)
    X = fits[np.flatnonzero(~ev.feasible)[np.argsort(ev.length[~ev.feasible], kind="stable")]]
    lower, upper, each, budget = problem.lower, problem.upper, 30, 120

    class Repaired(Exception):
        pass

    def one_by_one(x0: np.ndarray, allowance: int) -> tuple[np.ndarray, int]:
        best, spent = [np.inf, x0], [0]

        def share(x: np.ndarray) -> float:
            if spent[0] and np.array_equal(x, x0):
                return first
            x = np.clip(x, lower, upper)
            spent[0] += 1
            violated = problem.violations(x[None])[0]
            value = float(violated.any(axis=0).mean() + violated.any(axis=1).mean())
            if value < best[0]:
                best[:] = value, x
            if value == 0.0:
                raise Repaired
            return value

        try:
            first = share(x0)
            minimize(share, x0, method="Nelder-Mead", bounds=list(zip(lower, upper)),
                     options={"maxfev": allowance - 1, "initial_simplex": initial_simplex(x0, lower, upper),
                              "xatol": 0.0, "fatol": 0.0})
        except Repaired:
            pass
        return best[1], spent[0]

    expected, left, repaired, capped = X.copy(), budget, 0, 0
    for i, x in enumerate(X):
        if left <= 0:
            break
        expected[i], used = one_by_one(x, min(each, left))
        left, repaired = left - used, repaired + int(problem.evaluate(expected[i][None]).feasible[0])
        capped += used == each - 1  # its allowance spent (Nelder-Mead asks for the start again, not evaluated)
    together, spent = warm_start._repairs(problem, X, each, budget)
    assert 0 < repaired < len(X) and capped and left <= 0 and np.array_equal(expected[-1], X[-1])
    np.testing.assert_array_equal(together, expected)
    assert spent == budget - left


def test_a_symmetric_polylines_fit_is_given_its_mirror_image_too() -> None:
    """A polyline that is its own mirror image (across the bisector of start and goal, backwards) has two
    fits of the same sum of squares, mirror images of each other, of which rounding picks one: the warm start
    gets the other too (warm_start._mirrors), a curve within 1e-4 of the extent of the fit's mirror image
    (shapely's Hausdorff distance; the fit itself is 8e-4 of it away from there); a polyline that is not
    symmetric, or whose fit is itself symmetric, gets none."""
    from types import SimpleNamespace

    from curveplan.fit import fit_all
    from curveplan.warm_start import _mirrors

    problem = curveplan.build_problem(curveplan.load_config(
        {"scenario": {"name": "demo/slalom"}, "path": {"family": "bspline", "control_points": 6},
         "optimizer": {"name": "gwo"}}))
    symmetric = np.array([[0.5, 5.0], [2.5, 6.0], [3.0, 6.0], [4.75, 4.0], [5.25, 4.0], [7.0, 6.0], [7.5, 6.0],
                          [9.5, 5.0]])  # demo/slalom's shortest path round its posts
    lopsided = symmetric.copy()
    lopsided[2, 1] += 0.3
    level = np.array([[0.5, 5.0], [5.0, 7.0], [9.5, 5.0]])  # symmetric, and so is its fit
    paths = [SimpleNamespace(polyline=p) for p in (symmetric, lopsided, level)]
    fits = fit_all(problem.family, [p.polyline for p in paths])
    kept, mirrors = _mirrors(problem, paths, fits)
    assert kept == [0] and mirrors.shape == (1, problem.n_var)
    t = np.linspace(0.0, 1.0, 501)
    curve, image = problem.family.points(fits[:1], t)[0], problem.family.points(mirrors, t)[0]
    reflected = np.column_stack([10.0 - curve[::-1, 0], curve[::-1, 1]])  # x = 5 is the bisector here
    extent = problem.scenario.extent
    assert shapely.hausdorff_distance(shapely.LineString(reflected), shapely.LineString(image)) < 1e-4 * extent
    assert shapely.hausdorff_distance(shapely.LineString(curve), shapely.LineString(image)) > 5e-4 * extent
