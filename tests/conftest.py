"""Shared fixtures and helpers for curveplan's tests."""

from __future__ import annotations

import copy
import functools
import os
import pathlib
import sys
from typing import Any

# One BLAS thread, set before numpy loads: results then do not depend on the thread count (a sum's last digit
# can), and on two cores a second BLAS thread only slowed the fits' small SVDs down.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

import curveplan  # noqa: E402

#: pytester: tests of curveplan's pytest plugin (tests/test_contracts.py); cpu_time: each test's CPU time,
#: with CURVEPLAN_TEST_CPU=PREFIX (tests/cpu_time.py).
pytest_plugins = ["pytester", "cpu_time"]

# In CI, property-based tests draw the same examples every run, so a result does not depend on luck.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

#: A small inline scenario used by many tests: one obstacle of each basic kind.
MIXED: dict[str, Any] = {
    "scenario": {
        "name": "test/mixed",
        "bounds": [0.0, 10.0, 0.0, 10.0],
        "start": [0.5, 0.5],
        "goal": [9.5, 9.5],
        "obstacles": [
            {"kind": "rectangle", "x": [2.0, 4.0], "y": [1.0, 3.0]},
            {"kind": "circle", "center": [5.0, 5.0], "radius": 1.0},
            {"kind": "polygon", "vertices": [[6.0, 6.5], [8.0, 6.5], [7.0, 8.5]]},
        ],
    },
    "optimizer": {"name": "gwo", "population": 10, "iterations": 5, "seed": 3},
}


@pytest.fixture
def mixed() -> dict[str, Any]:
    """A fresh copy of :data:`MIXED`, to modify freely."""
    return copy.deepcopy(MIXED)


@functools.cache
def builtin_plugins() -> curveplan.manager.Plugins:
    """The built-in plugins only (no entry-point autoload), one manager per worker, for helpers that build
    many problems (``load_config(..., plugins=builtin_plugins())``; a manager costs 15-25 ms, and
    hypothesis examples build one or more problems each). Not to be changed: a test that registers plugins
    takes the :func:`plugins` fixture."""
    return curveplan.get_plugin_manager(autoload=False)


@pytest.fixture
def plugins() -> curveplan.manager.Plugins:
    """Built-in plugins only (no entry-point autoload), so installed third-party plugins cannot interfere."""
    return curveplan.get_plugin_manager(autoload=False)


#: :func:`shared_fits`'s fits, kept for the worker's session: (family class, scenario, options, polyline,
#: evaluations) -> the decision variables.
_FITS: dict[tuple[Any, ...], np.ndarray] = {}


@pytest.fixture
def shared_fits(monkeypatch):
    """The warm start's fits (:func:`curveplan.fit.fit` and :func:`~curveplan.fit.fit_all` as
    :mod:`curveplan.warm_start` calls them) computed once per worker for each family and polyline (or list of
    polylines); returns the one-polyline fit. A fit is a deterministic function of the family
    (its class, scenario and options) and the polyline alone, and it is most of a warm start's cost (0.1-0.4 s
    each, 16 or more per problem), so tests that build the same problem again (paper/combination-1 in four
    tests of two modules, kept on one worker by their xdist group "combination-1") fit its polylines once. Not
    for tests of the fit itself (tests/test_fit.py)."""
    import inspect

    from curveplan import warm_start

    real = warm_start.fit
    signature = inspect.signature(real)

    def cached(family: Any, polyline: Any, *args: Any, **kwargs: Any) -> np.ndarray:
        bound = signature.bind(family, polyline, *args, **kwargs)
        bound.apply_defaults()  # fit(f, p) and fit(f, p, 300) are one fit
        rest = tuple((name, repr(value)) for name, value in list(bound.arguments.items())[2:])
        line = np.asarray(polyline, dtype=float)
        key = (type(family), family.scenario, repr(family.options), line.shape, line.tobytes(), rest)
        if key not in _FITS:
            _FITS[key] = real(family, polyline, *args, **kwargs)
        return _FITS[key].copy()

    real_all = warm_start.fit_all

    def cached_all(family: Any, polylines: Any, evaluations: int = 300) -> np.ndarray:  # the fits together
        lines = [np.asarray(p, dtype=float) for p in polylines]
        key = (type(family), family.scenario, repr(family.options), tuple((p.shape, p.tobytes()) for p in lines),
               repr(evaluations))
        if key not in _FITS:
            _FITS[key] = real_all(family, lines, evaluations)
        return _FITS[key].copy()

    monkeypatch.setattr(warm_start, "fit", cached)
    monkeypatch.setattr(warm_start, "fit_all", cached_all)
    return cached


def hausdorff(a: Any, b: Any) -> float:
    """``shapely.hausdorff_distance`` of the polylines with vertices *a* and *b* ((n, 2) arrays): GEOS's discrete
    Hausdorff distance, the largest distance from a vertex of either polyline to the other polyline, measured
    here through an STRtree of each one's segments (GEOS's ``distance`` of the vertex to its nearest segment)
    instead of GEOS's loop over every vertex and segment, which is quadratic: 0.12-0.2 s for two polylines of
    2,001 vertices against 0.025 s. The same value within a few units in the last place (4e-14 relative on 20
    pairs of 2,001-vertex curves)."""
    import shapely

    def one_way(p: np.ndarray, q: np.ndarray) -> float:
        tree = shapely.STRtree(shapely.linestrings(np.stack([q[:-1], q[1:]], axis=1)))
        _, distance = tree.query_nearest(shapely.points(p), return_distance=True, all_matches=False)
        return float(distance.max())

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return max(one_way(a, b), one_way(b, a))


def _tiny_png() -> bytes:
    """A valid 1 x 1 PNG (one white pixel), built with zlib: what :func:`unrender` writes for a figure."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)  # 1 x 1, 8-bit RGB
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b"\x00\xff\xff\xff"))
            + chunk(b"IEND", b""))


def unrender(patch: pytest.MonkeyPatch, keep: tuple[str, ...] = ()) -> None:
    """Figures built but not rendered, for tests of what a command writes beside its figures: matplotlib's
    ``Figure.savefig`` writes a 1 x 1 PNG to the file instead of laying the figure out and drawing it (the
    constrained layout and the Agg rendering: most of a `curveplan run`'s 0.3 s of figures, half of a study
    report's time), except for files named in *keep*. Every figure is still built, artists and all, and every
    file is still written where it was, so a test's listing of the folder, report.md and report.html's
    embedded images keep their claims; a test that reads a figure (its size, its pixels, its PNG) keeps it
    in *keep* or does not take this. *patch*: a test's monkeypatch, or a module fixture's
    ``pytest.MonkeyPatch.context()``."""
    from matplotlib.figure import Figure

    real, png = Figure.savefig, _tiny_png()

    def savefig(self: Figure, fname: Any, *args: Any, **kwargs: Any) -> None:
        if isinstance(fname, (str, os.PathLike)) and pathlib.Path(fname).name not in keep:
            pathlib.Path(fname).write_bytes(png)
        else:  # a kept figure, or a file object (an animation's frames)
            real(self, fname, *args, **kwargs)

    patch.setattr(Figure, "savefig", savefig)


@pytest.fixture
def unrendered_figures(monkeypatch) -> None:
    """:func:`unrender` for one test: every figure it saves is a 1 x 1 PNG."""
    unrender(monkeypatch)


@pytest.fixture
def rejects(tmp_path, capsys):
    """``rejects(text, *expected)``: `curveplan run` on a config file holding *text* exits with status 2,
    prints one line (no traceback) that names the file and contains every *expected* fragment, and runs
    nothing."""
    from curveplan.cli import main

    def check(text: str, *expected: str) -> None:
        path = tmp_path / "bad.toml"
        path.write_text(text)
        assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
        assert err.startswith(f"curveplan: error: {path}: ")
        for fragment in expected:
            assert fragment in err
        assert not (tmp_path / "out").exists()  # nothing ran

    return check


@pytest.fixture
def install_plugin(tmp_path, monkeypatch):
    """``install_plugin(module, code) -> folder``: *code* as the module *module* of a distribution (its name
    *module* with dashes, version 1.2) with an entry point in the ``curveplan`` group, in *folder*, which is
    put on ``sys.path`` (a subprocess finds it through ``PYTHONPATH=folder``); entry-point autoload is on. The
    module is forgotten afterwards."""
    installed: list[str] = []

    def install(module: str, code: str) -> pathlib.Path:
        (tmp_path / f"{module}.py").write_text(code)
        info = tmp_path / f"{module}-1.2.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module.replace('_', '-')}\nVersion: 1.2\n")
        (info / "entry_points.txt").write_text(f"[curveplan]\n{module} = {module}\n")
        monkeypatch.syspath_prepend(str(tmp_path))
        monkeypatch.delenv("CURVEPLAN_DISABLE_PLUGIN_AUTOLOAD", raising=False)
        installed.append(module)
        return tmp_path

    yield install
    for module in installed:
        sys.modules.pop(module, None)


@pytest.fixture(scope="session")
def cli_study(tmp_path_factory) -> dict[str, Any]:
    """``curveplan study`` of test_studies.py's :data:`SIX_SEEDS` (one scenario, 4 cells x 6 seeds) with its
    report, run once per worker for the tests of what the command prints and writes (in test_studies.py and
    test_studies_across.py, all in the xdist group "cli-study", so one worker runs it): its exit status,
    stdout and stderr, the study file, the output folder and, for each run, what stdout held when the run
    started. The tests only read the folder (or run the same study into it again, which adds nothing);
    of the report's figures the three they read are rendered (:func:`unrender`)."""
    import contextlib
    import io

    from test_studies import SIX_SEEDS, write

    from curveplan.cli import main
    from curveplan.studies import runner

    folder = tmp_path_factory.mktemp("cli-study")
    path, out = write(folder, SIX_SEEDS), folder / "out"
    stdout, stderr, before = io.StringIO(), io.StringIO(), []
    real = runner.execute

    def execute(task: Any) -> Any:
        before.append(stdout.getvalue())
        return real(task)

    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        patch.setattr(runner, "execute", execute)
        unrender(patch, keep=("ratio.png", "anytime.png", "ecdf.png"))  # the figures its tests read
        status = main(["study", str(path), "--out", str(out)])
    return {"status": status, "stdout": stdout.getvalue(), "stderr": stderr.getvalue(), "path": path, "out": out,
            "before": before}
