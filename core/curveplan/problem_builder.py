"""A config's problem: :func:`build_problem` (the scenario, path family, compiled collision model and
constraint handling, with the checks that a run can be made at all: the start and goal outside the obstacles
and their clearance, the basis and populations within memory), and the one problem cache of a process
(:func:`problem_for`, :func:`loaded_config`), which :mod:`curveplan.run`, studies and the CLI share.
"""

from __future__ import annotations

import copy
import json
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from .config import Config, load_config
from .errors import ConfigError, InapplicableError
from .output import finite
from .problem import RouteProblem

__all__ = ["ConfigLike", "as_config", "build_problem", "problem_for", "loaded_config", "MAX_BASIS_ENTRIES",
           "MAX_POPULATION_ENTRIES"]

ConfigLike = Config | str | os.PathLike[str] | Mapping[str, Any]


def as_config(config: ConfigLike) -> Config:
    """*config* itself when it is a :class:`Config`, else :func:`~curveplan.config.load_config` of it (a path to
    a TOML file, or a mapping of its tables)."""
    return config if isinstance(config, Config) else load_config(config)


#: Problems built in this process, by :func:`_problem_key`, with the config they were built for; the most
#: recent few (a worker of a study builds each cell's problem once: FCL and shapely objects are never
#: pickled, they are rebuilt from plain data).
_PROBLEMS: dict[str, tuple[Config, RouteProblem]] = {}
_MAX_PROBLEMS = 64


def _problem_key(resolved: Mapping[str, Any]) -> str:
    """The JSON of a resolved config with every optimizer's seed set to 0: the seed does not change the
    problem (the optimizers' populations do: :func:`build_problem` checks their sizes)."""
    plain = {**resolved, "optimizer": [{**o, "seed": 0} for o in resolved["optimizer"]]}
    return json.dumps(finite(plain), sort_keys=True)


def _plugin_classes(config: Config) -> tuple[type[Any], ...]:
    return (config.path.cls, config.checker.cls, config.constraint.cls, *map(type, config.scenario.obstacles))


def problem_for(config: Config) -> RouteProblem:
    """*config*'s problem, built once per process: by the JSON of the resolved config (seeds aside), so a
    config loaded again from the same file or from a study's plain data reuses it, and with the same plugin
    classes (a test's plugin of the same name is another problem). A RouteProblem is not changed by
    evaluating, running or verifying on it (about 0.5 ms per build at the paper's scenes, seconds with a
    mesh or a warm start: the shortest paths and the warm start are cached on the problem)."""
    key = _problem_key(config.resolved)
    hit = _PROBLEMS.get(key)
    if hit is not None and _plugin_classes(hit[0]) == _plugin_classes(config):
        return hit[1]
    problem = build_problem(config)
    _PROBLEMS.pop(key, None)
    if len(_PROBLEMS) >= _MAX_PROBLEMS:
        _PROBLEMS.pop(next(iter(_PROBLEMS)))
    _PROBLEMS[key] = (config, problem)
    return problem


def loaded_config(resolved: Mapping[str, Any]) -> Config:
    """The :class:`Config` of a resolved config given as plain data (what a study sends to its workers): the
    one :func:`problem_for` cached for it, else loaded anew."""
    hit = _PROBLEMS.get(_problem_key(resolved))
    return hit[0] if hit is not None else load_config(copy.deepcopy(dict(resolved)))


def build_problem(config: ConfigLike) -> RouteProblem:
    """The configured problem: scenario, path family, compiled collision model and constraint handling.

    :raises ConfigError: the family or checker cannot serve the scenario or the configured test, or the start
        or goal lies inside an obstacle (or, for the continuous test, on the bounds); naming the key.
    """
    config = as_config(config)
    scenario = config.scenario
    try:
        family = config.path.build(scenario, samples=config.samples)
    except InapplicableError as err:
        raise ConfigError("path.family", str(err), config.source) from None
    _check_sizes(config, family)
    checker = config.checker.build()
    try:
        model = checker.compile(scenario)
    except InapplicableError as err:
        raise ConfigError("checker.backend", str(err), config.source) from None
    except ConfigError as err:  # an obstacle's outline too large at the checker's tolerance
        raise ConfigError("checker.tolerance", err.message if not err.key else f"{err.key}: {err.message}",
                          config.source) from None
    points = np.array([[scenario.start, scenario.goal]], dtype=float)
    ends = model.inside(points)[0]
    near = model.within(points, config.clearance)[0] if config.clearance > 0 else ends
    for j, key in enumerate(("start", "goal")):
        hit = np.flatnonzero(ends[:, j])
        if hit.size:
            i = int(hit[0])
            raise ConfigError(f"scenario.{key}", f"the {key} {list(getattr(scenario, key))} lies inside "
                              f"{_obstacle_label(scenario, i)}", config.source)
        hit = np.flatnonzero(near[:, j])
        if hit.size:  # every route starts (or ends) there: none can keep the clearance
            i = int(hit[0])
            raise ConfigError(f"scenario.{key}", f"the {key} {list(getattr(scenario, key))} lies within the "
                              f"clearance {config.clearance:g} (objective.clearance) of "
                              f"{_obstacle_label(scenario, i)}, so no route can keep it: "
                              "move the point or lower the clearance", config.source)
    try:
        problem = RouteProblem(scenario, family, model, config.constraint.build(), clearance=config.clearance,
                               max_curvature=config.max_curvature, test=config.test,
                               test_tolerance=config.test_tolerance, tolerance=config.verification_tolerance)
    except InapplicableError as err:
        raise ConfigError("checker.test", str(err), config.source) from None
    if config.test == "continuous":
        for key in ("start", "goal"):
            point = np.asarray(getattr(scenario, key))
            if min((point - scenario.lower).min(), (scenario.upper - point).min()) <= problem.test_tolerance:
                raise ConfigError(f"scenario.{key}", f"the {key} {point.tolist()} lies on the bounds (within the "
                                  f"continuous test's tolerance {problem.test_tolerance:.3g}), which the continuous "
                                  "test treats as a wall: move it inside, or set checker.test = \"samples\"",
                                  config.source)
    return problem


def _obstacle_label(scenario: Any, i: int) -> str:
    """Obstacle *i* of the collision model as a message names it: the scenario's record, or (a world the
    model compiled, a robot's scene) the model's obstacle i."""
    if i < len(scenario.obstacles):
        return f"obstacle scenario.obstacles[{i}] ({scenario.obstacles[i].name})"
    return f"the collision model's obstacle {i} (the world's {'scene and robot' if scenario.world else 'obstacles'})"


#: The most entries (samples x basis width) of a family's basis, and (population x decision variables) of an
#: optimizer's population: each costs a few arrays of that many floats, so these keep a run's memory to about
#: a gigabyte whatever the config says (evaluations are chunked beyond this, see RouteProblem.evaluate).
MAX_BASIS_ENTRIES = 1 << 24
MAX_POPULATION_ENTRIES = 1 << 24


def _check_sizes(config: Config, family: Any) -> None:
    """ConfigError naming ``path.samples`` or ``optimizer.population`` when the basis or a population would
    not fit the limits above (checked before anything is allocated for them)."""
    k = family.n_var
    basis = config.samples * (k / config.scenario.dim + 2.0)
    if basis > MAX_BASIS_ENTRIES:
        raise ConfigError("path.samples", f"{config.samples} samples of a curve of {k} decision variables take a "
                          f"basis of {basis:.3g} entries; at most {MAX_BASIS_ENTRIES} (fewer samples or variables)",
                          config.source)
    for i, spec in enumerate(config.optimizers):
        if spec.budget.population * k > MAX_POPULATION_ENTRIES:
            key = f"optimizer[{i}].population" if len(config.optimizers) > 1 else "optimizer.population"
            raise ConfigError(key, f"a population of {spec.budget.population} routes of {k} decision variables "
                              f"is {spec.budget.population * k:.3g} numbers; at most {MAX_POPULATION_ENTRIES}",
                              config.source)
