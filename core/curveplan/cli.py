"""The ``curveplan`` command line: ``run``, ``evaluate``, ``study``, ``plugins``, ``schema`` and the commands
plugins add (``paper``).

While ``run`` works, a progress bar per optimizer (tqdm) shows on stderr when stderr is a terminal, unless
``--quiet``; what runs is printed before the runs.

Results go to standard output; warnings and progress go to standard error through the ``curveplan`` logger
(``-q`` keeps only warnings and errors, ``-v`` adds debug lines). A user's mistake (a bad config, an unknown
plugin, bad ``--params``) prints one line naming the file and the key and exits with status 2; ``--debug``
shows the traceback instead. When the reader of standard output goes away (``curveplan plugins | head -1``)
the command ends quietly with status 141, as a process killed by SIGPIPE does in a shell.

The plugin manager is built only when it is needed: not for ``--version``, and for ``run`` and ``evaluate``
only once, by :func:`load_config` (which honours the config's ``[plugins] disable``).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import errno
import logging
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from . import __version__
from .config import OptimizerSpec, load_config
from .errors import ConfigError, CurveplanError
from .interfaces import Command
from .manager import get_plugin_manager
from .output import dumps, output_folder
from .result import OptimizeResult
from .run import Report, build_problem, decision_variables, problem_for, run_one, versions
from .studies import add_parallel_arguments, load_study, study

__all__ = ["main"]

#: The exit status after the reader of standard output closed it: 128 + SIGPIPE, what a shell reports for a
#: process killed by that signal (``yes | head -1``).
EXIT_BROKEN_PIPE = 141

#: The exit status after Ctrl-C: 128 + SIGINT, as a shell reports it.
EXIT_INTERRUPTED = 130

#: The commands curveplan itself provides; any other command comes from a plugin.
_CORE_COMMANDS = ("run", "evaluate", "plugins", "study", "schema")

_log = logging.getLogger("curveplan")


def _parser(commands: Sequence[Command] = ()) -> argparse.ArgumentParser:
    names = [*_CORE_COMMANDS, *(c.name for c in commands if c.name not in _CORE_COMMANDS)]
    parser = argparse.ArgumentParser(prog="curveplan", description="Plan collision-free routes as parametric "
                                     f"curves searched by meta-heuristics. Commands: {', '.join(names)}.")
    parser.add_argument("--version", action="version", version=f"curveplan {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks for errors")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="also print debug lines on stderr")
    parser.add_argument("-q", "--quiet", dest="less", action="count", default=0,
                        help="no progress lines and no summary; only warnings and errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("run", help="plan routes as a config file says; write result.json and figures")
    p.add_argument("config", metavar="FILE", help="a TOML config (see examples/)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: results/<config name>)")
    p.add_argument("--force", action="store_true", help="replace what a previous run left in --out")
    p.add_argument("--seed", type=int, metavar="N", help="seed for every optimizer, replacing the config's")
    p.add_argument("--quiet", action="store_true", help="print nothing (as the global -q)")
    p.add_argument("--animate", action="store_true", help="also write path.gif, a route animated, where the "
                   "problem's collision model animates its routes (a robot arm's)")

    p = sub.add_parser("evaluate", help="evaluate given decision variables on a config's problem; print JSON")
    p.add_argument("config", metavar="FILE")
    p.add_argument("--params", required=True, metavar="V1,V2,...",
                   help="decision variables, comma-separated (for a cubic Bezier: B1x,B1y,B2x,B2y)")

    p = sub.add_parser("study", help="run a study file: cells x seeds; write runs, summary, tests and a report")
    p.add_argument("config", metavar="FILE", help="a study file: a run config plus [study] (docs/studies.md)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: results/<file name>); a rerun into it "
                   "does only the runs not finished there")
    add_parallel_arguments(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")

    p = sub.add_parser("plugins", help="list every registered plugin contribution")
    p.add_argument("--json", action="store_true", help="print JSON")

    p = sub.add_parser("schema", help="print the JSON Schema of a run config (or of a study file) with the "
                       "installed plugins' keys")
    p.add_argument("--study", action="store_true", help="the schema of a study file instead")

    for command in commands:
        p = sub.add_parser(command.name, help=command.description)
        command.add_arguments(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    options, command = _global_options(argv)
    _tolerant_streams()
    if "--version" in options:  # what argparse would print, without building the plugin manager first
        print(f"curveplan {__version__}")
        return 0
    _configure_logging(_verbosity(options))
    debug = "--debug" in options
    try:
        try:
            commands = [] if command in _CORE_COMMANDS else list(get_plugin_manager().commands)
            args = _parser(commands).parse_args(argv)
            handlers = {"run": _run, "evaluate": _evaluate, "plugins": _plugins, "study": _study, "schema": _schema,
                        **{c.name: c.run for c in commands}}
            status = handlers[args.command](args)
        except CurveplanError as err:  # a bad config, an unknown name, two plugins providing one name
            if debug:
                raise
            _error(str(err))
            return 2
        sys.stdout.flush()  # a closed pipe or a full device shows here, inside the handlers below
        return status
    except BrokenPipeError:
        # As the Python docs advise (signal module, "Note on SIGPIPE"): point stdout at devnull so that the
        # interpreter's final flush does not fail again, then exit quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except KeyboardInterrupt as err:  # a study says what it saved (the message), a run keeps its old folder
        if debug:
            raise
        _error(f"interrupted: {err}" if str(err) else "interrupted")
        return EXIT_INTERRUPTED
    except OSError as err:
        if debug or err.errno not in (errno.ENOSPC, errno.EIO, errno.EDQUOT):
            raise
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        _error(f"cannot write to standard output: {err.strerror}")
        return 2


def _tolerant_streams() -> None:
    """Let stdout and stderr print any text: a character the terminal's encoding lacks (an ASCII-only
    locale) becomes an escape instead of an error."""
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")


def _printable(text: str) -> str:
    """*text* with control characters (newlines, ANSI escapes, ...) escaped, so that text taken from a
    user's input prints as one line and cannot drive the terminal."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)


def _error(message: str) -> None:
    """The one line a user's mistake prints on stderr."""
    print(f"curveplan: error: {_printable(message)}", file=sys.stderr)


def _global_options(argv: Sequence[str]) -> tuple[list[str], str | None]:
    """The options before the command (all global options are flags) and the command, if any."""
    for i, arg in enumerate(argv):
        if not arg.startswith("-"):
            return list(argv[:i]), arg
    return list(argv), None


def _verbosity(options: Sequence[str]) -> int:
    """The count of -v/--verbose less the count of -q/--quiet among the global *options* (``-vv`` is two)."""
    level = 0
    for option in options:
        if option.startswith("--"):
            level += (option == "--verbose") - (option == "--quiet")
        else:
            level += option.count("v") - option.count("q")
    return level


class _StderrHandler(logging.Handler):
    """Writes to the current ``sys.stderr`` (looked up per record, so redirections such as pytest's apply):
    progress lines as they are, warnings and errors as ``curveplan: warning: ...``."""

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        if record.levelno != logging.INFO:
            message = f"curveplan: {record.levelname.lower()}: {message}"
        sys.stderr.write(message + "\n")
        sys.stderr.flush()


_HANDLER = _StderrHandler()


def _configure_logging(verbosity: int) -> None:
    """Send the ``curveplan`` logger to stderr: progress and warnings; with -q only warnings and errors; with
    -v debug lines too."""
    _log.setLevel(logging.DEBUG if verbosity > 0 else logging.INFO if verbosity == 0 else logging.WARNING)
    if _HANDLER not in _log.handlers:
        _log.addHandler(_HANDLER)
    _log.propagate = False


def _run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    config = load_config(args.config, seed=args.seed)
    loaded = time.perf_counter()
    folder = output_folder(_out(args), force=args.force)
    out = folder.path
    quiet = args.quiet or args.less > 0
    if not quiet:  # what runs, before the runs: a long run is not silent
        labels = ", ".join(_printable(spec.label or spec.name) for spec in config.optimizers)
        print(_printable(f"{config.scenario.name}: {config.path.name} path, {config.checker.name} checker, "
                         f"{config.constraint.name} constraint; running {labels}"), flush=True)
    _log.debug("running %d optimizer(s) of %s", len(config.optimizers), config.source)
    bars = not quiet and sys.stderr.isatty()
    runs, warm = [], False
    for i, spec in enumerate(config.optimizers):
        setup = ["the problem", "the lower bound"] if i == 0 else []
        if spec.init == "shortest-path" and not warm:  # computed once, by the first run that starts from it
            setup.append("the warm start")
            warm = True
        with _progress(spec, setup, show=bars) as callback:
            runs.append(run_one(config, spec, callback=callback))
    report = Report(config=config.resolved, versions=versions(config), runs=tuple(runs), problem=problem_for(config))
    ran = time.perf_counter()
    data = report.to_dict()
    written = ["result.json", "path.png", "convergence.png"]

    def files(staging: Path) -> None:
        from .plotting import plot_convergence, plot_routes, write_animation

        (staging / "result.json").write_text(dumps(data, indent=2) + "\n", encoding="utf-8")
        plot_routes(report.problem, report.runs, staging / "path.png")
        plot_convergence(report.runs, staging / "convergence.png")
        if args.animate and write_animation(report.problem, report.runs, staging / "path.gif"):
            written.append("path.gif")

    folder.write(files)
    if args.animate and "path.gif" not in written:
        _log.warning("--animate: no path.gif written: %s", "no run found a route"
                     if all(r.result.x is None for r in report.runs) else
                     f"{_printable(config.scenario.name)}'s collision model animates no routes (a robot arm's does)")
    end = time.perf_counter()
    if not quiet:
        bound = report.problem.lower_bound
        what = "shortest collision-free polyline" if config.scenario.dim == 2 else "straight start-goal distance"
        print(f"  lower bound {bound:.6g}, the {what} (the ratio's denominator)")
        for r, d in zip(report.runs, data["runs"]):
            length = "-" if d["length"] is None else f"{d['length']:.6g}"
            found = d["first_feasible_iteration"]
            verified = {None: "n/a", True: "yes", False: "no"}[d["verified"]]
            label = _printable(r.display_label)
            ratio = "-" if d["ratio"] is None else f"{d['ratio']:.4f}"
            print(f"  {label:<10} length {length:<10} ratio {ratio:<7} fitness {d['fitness']:<10.6g} "
                  f"feasible {'yes' if d['feasible'] else 'no':<3} verified {verified:<3} "
                  f"evaluations {d['evaluations']:<6} first feasible at iteration {'-' if found is None else found:<3} "
                  f"{r.seconds:.4f} s (setup {r.setup_seconds:.4f}, search {r.search_seconds:.4f}, polish "
                  f"{r.polish_seconds:.4f}, verify {r.verify_seconds:.4f})  seed {r.seed}")
            if r.tunnels:
                print(f"  {label}: WARNING: the best route passed the check at its {config.samples} "
                      "samples but failed verification: between two samples it enters an obstacle (or its "
                      "clearance).")
                fallback = d["best_verified"]
                print(f"  {label}: best verified route seen: length {fallback['length']:.6g}, fitness "
                      f"{fallback['fitness']:.6g}, params {fallback['params']}" if fallback else
                      f"  {label}: none of the routes it evaluated passes verification.")
        print(_printable(f"wrote {', '.join(str(out / name) for name in written)}"))
        print(f"{end - start:.2f} s in all: loading the config {loaded - start:.2f} s, the runs {ran - loaded:.2f} s, "
              f"writing the files and figures {end - ran:.2f} s")
    return 0


@contextlib.contextmanager
def _progress(spec: OptimizerSpec, setup: Sequence[str], *,
              show: bool) -> Iterator[Callable[[OptimizeResult], None] | None]:
    """A progress bar on stderr for one optimizer's run, counting its evaluations (tqdm), or None when not
    *show*. Until the first iteration the bar names what the run's *setup* builds (the problem and its lower
    bound for the first run, the warm start for the first that starts from it), which may take a while."""
    if not show:
        yield None
        return
    from tqdm import tqdm

    label = _printable(spec.label or spec.name)
    total = spec.budget.evaluations
    desc = f"{label} (building {', '.join(setup)})" if setup else label
    with tqdm(total=total, unit="ev", desc=desc, file=sys.stderr, dynamic_ncols=True) as bar:
        bar.refresh()

        def callback(result: OptimizeResult) -> None:
            if bar.desc != label:
                bar.set_description(label, refresh=False)
            bar.update(min(result.nfev, total) - bar.n)

        yield callback


def _out(args: argparse.Namespace) -> Path:
    """The output folder: ``--out``, or ``results/<config name>``; an empty ``--out`` is refused (it would
    silently mean the default)."""
    if args.out is None:
        return Path("results") / Path(args.config).stem
    if not args.out:
        raise ConfigError("--out", "expected a folder name, got an empty string")
    return Path(args.out)


def _study(args: argparse.Namespace) -> int:
    import signal

    checked = load_study(args.config)
    out = _out(args)
    quiet = args.quiet or args.less > 0
    runs = len(checked.cells) * len(checked.seeds)
    _log.debug("study %s: %d cells x %d seeds", checked.source, len(checked.cells), len(checked.seeds))

    def terminate(signum: int, frame: object) -> None:
        raise KeyboardInterrupt  # finished runs are on disk already; the rerun does the rest

    def started(todo: int) -> None:  # what runs, before the runs
        if not quiet:
            print(f"{_printable(checked.source)}: {len(checked.cells)} cells x {len(checked.seeds)} seeds = {runs} "
                  "runs", flush=True)

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        result = study(checked, out, jobs=args.jobs, dask=args.dask, progress=not quiet, started=started)
    except KeyboardInterrupt:
        saved = _saved_runs(out, {cell.key(seed) for cell, seed in checked.runs()})
        raise KeyboardInterrupt(f"{saved} of {runs} runs are saved in {out}; run the same command again to do "
                                f"the other {runs - saved}") from None
    finally:
        signal.signal(signal.SIGTERM, previous)
    if not quiet:
        print(f"  {result.ran} run now, {runs - result.ran} found finished; {result.seconds:.1f} s wall time "
              f"(loading {checked.seconds:.1f} s), the runs' own time {result.run_seconds:.1f} s")
        width = max((len(c.scenario) for c in checked.cells), default=0)
        for row in result.summary():
            ratio = "-" if row["ratio_median"] is None else f"{row['ratio_median']:.4f}"
            scenario, label = _printable(row["scenario"]), _printable(row["label"])
            print(f"  {scenario:<{width}}  {label:<24} success {row['successes']}/{row['runs']}  median ratio {ratio}")
        written = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
        print(_printable(f"wrote {out}: {', '.join(written)}"))
    return 0


def _saved_runs(out: Path, keys: set[str]) -> int:
    """How many of the runs *keys* the study's runs.jsonl in *out* holds (complete lines; what a rerun
    reuses)."""
    import json

    try:
        lines = (out / "runs.jsonl").read_text(encoding="utf-8").splitlines()
    except OSError:
        return 0
    found = set()
    for line in lines:
        with contextlib.suppress(ValueError, TypeError, AttributeError):
            found.add(json.loads(line).get("key"))
    return len(found & keys)


def _evaluate(args: argparse.Namespace) -> int:
    problem = build_problem(load_config(args.config))
    try:
        params = [float(v) for v in args.params.split(",")]
    except ValueError:
        raise ConfigError("--params", f"expected comma-separated numbers, got {args.params[:200]!r}") from None
    print(dumps(problem.assess(decision_variables(problem, params, "--params")).row(0)))
    return 0


def _plugins(args: argparse.Namespace) -> int:
    plugins = get_plugin_manager()
    infos = plugins.describe()
    if args.json:
        print(dumps({"plugins": [vars(i) for i in infos],
                     "broken": [dataclasses.asdict(b) for b in plugins.broken]}, indent=2))
        return 0
    rows = [[i.kind, i.name, i.distribution, i.version, i.plugin] for i in infos]
    rows += [["broken plugin", b.plugin, b.distribution, b.version, f"{b.entry_point}: {b.error}"]
             for b in plugins.broken]
    rows = [[_printable(cell) for cell in row] for row in rows]
    widths = [max((len(row[c]) for row in rows), default=0) for c in range(4)]  # columns sized to content
    for row in rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths)) + "  " + row[4])
    return 0


def _schema(args: argparse.Namespace) -> int:
    from .schema import config_schema, study_schema

    print(dumps(study_schema() if args.study else config_schema(), indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
