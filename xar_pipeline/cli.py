"""The ``xar`` command: ``xar run MANIFEST --out DIR``, ``xar validate MANIFEST``,
``xar compare A.graphml B.graphml``, ``xar analyze ANSWERS.csv [--out DIR]``,
``xar ask RUN [QUESTION]``, ``xar study RUN --out STUDY``, ``xar study export STUDY``,
``xar sweep MANIFEST --seeds 0-19``, ``xar serve FOLDER...`` (runs and studies).

A run's process-wide settings are applied by ``run_experiment`` itself
(:mod:`xar_pipeline.settings`), so this command and a Python caller get the same results.

One error boundary, :func:`main`: a user's error (:class:`XarError`) and every failure xar
can foresee (a file that cannot be read or written, input nested too deeply, memory run out)
print one line, ``xar: error: ...``, and exit with status 2, never a traceback; text from a
user's file is printed with its control characters escaped. Anything else is a bug in xar:
one line says so and names a file holding the full traceback (status 70).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import traceback

from xar_pipeline.errors import XarError, printable

BUG = 70  # EX_SOFTWARE: the exit status of a failure that is xar's own


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except KeyboardInterrupt:
        print("xar: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the one boundary: every failure is one line
        return _report(exc)


def _report(exc: Exception) -> int:
    """Print the one line ``exc`` deserves; the exit status."""
    foreseen = _foreseen(exc)
    if foreseen is not None:
        print(f"xar: error: {printable(foreseen)}", file=sys.stderr)
        return 2
    where = _traceback_file(exc)
    from xar_pipeline._version import __version__

    print(printable(f"xar: internal error ({type(exc).__name__}: {str(exc)[:200]}); this is a "
                    f"bug in xar {__version__}, not in your input: please report it with the "
                    f"full traceback, in {where}"), file=sys.stderr)
    return BUG


def _foreseen(exc: Exception) -> str | None:
    """The message of a failure xar foresees, or None for a bug."""
    if isinstance(exc, XarError):
        return str(exc)
    if isinstance(exc, OSError):  # a full disk, an immutable folder, a name too long
        name = exc.filename if exc.filename is not None else "a file"
        return f"{name}: {exc.strerror or exc}; allowed: a path you can read and write, " \
               "with space left"
    if isinstance(exc, RecursionError):
        return "input nested too deeply to read (a file of hundreds of nested lists or " \
               "mappings); allowed: the files xar writes, or a hand-written manifest"
    if isinstance(exc, MemoryError):
        return "out of memory: a setting or file asks for more than this machine has; " \
               "allowed: sizes this machine can hold (see the bounds in the README)"
    return None


def _traceback_file(exc: Exception) -> str:
    """Write the full traceback of ``exc`` to a new private file; its path."""
    text = "".join(traceback.format_exception(exc))
    try:
        fd, path = tempfile.mkstemp(prefix=f"xar-bug-{time.strftime('%Y%m%d-%H%M%S')}-",
                                    suffix=".txt")
        with os.fdopen(fd, "w", encoding="utf-8") as file:
            file.write(text)
        return path
    except OSError:  # nowhere to write it: the last lines of it, then
        return "(no file could be written) " + " | ".join(text.splitlines()[-3:])


def build_parser() -> argparse.ArgumentParser:
    """The ``xar`` parser: one subcommand a key of :data:`COMMANDS`, in the order of its help."""
    parser = argparse.ArgumentParser(prog="xar", description="Explainable autonomous robots.")
    commands = parser.add_subparsers(dest="command", required=True)
    _add_run_parsers(commands)
    _add_ask_parser(commands)
    _add_study_parser(commands)
    _add_sweep_parser(commands)
    _add_serve_parser(commands)
    return parser


def _add_run_parsers(commands) -> None:
    """``xar run``, ``xar validate``, ``xar compare`` and ``xar analyze``."""
    run = commands.add_parser("run", help="run an experiment manifest into a run folder")
    run.add_argument("manifest")
    run.add_argument("--out", required=True, help="the run folder to write (reused if present)")
    run.add_argument("--force", action="store_true", help="write into --out even if it is a "
                     "non-empty folder that is not an xar run folder")
    validate = commands.add_parser("validate", help="check a manifest without running it")
    validate.add_argument("manifest")
    compare = commands.add_parser("compare", help="list where two world models differ")
    compare.add_argument("first")
    compare.add_argument("second")
    analyze = commands.add_parser("analyze", help="analyse the answers of a user study (CSV)")
    analyze.add_argument("answers", help="the answers file; format: xar_pipeline/evaluation/"
                         "analyze.py or the README")
    analyze.add_argument("--out", help="a folder to write analysis.json into")


def _add_ask_parser(commands) -> None:
    """``xar ask RUN [QUESTION]``."""
    ask = commands.add_parser("ask", help="ask a finished run's robot why / why not")
    ask.add_argument("run", help="a run folder (xar run ... --out RUN)")
    ask.add_argument("question", nargs="?", help="e.g. 'why not left at (2,3) facing east?'; "
                     "without it, questions are read one a line from standard input")
    ask.add_argument("--scenario", help="the scenario whose room is asked about (default: the "
                     "run's first)")
    ask.add_argument("--condition", help="the condition whose sentence answers (key/door: "
                     "wmimp, imp, compwm, incompwm, random, all; default wmimp)")
    ask.add_argument("--session", help="questions of one session build one estimate of the "
                     "user's map (kept in RUN/ask/SESSION/; default: default)")
    ask.add_argument("--json", action="store_true", help="print the typed answer as JSON")


def _add_study_parser(commands) -> None:
    """``xar study RUN --out STUDY`` and ``xar study export STUDY``."""
    study = commands.add_parser(
        "study", help="prepare a user study from a run (xar study RUN --out STUDY), or write "
        "its answers for xar analyze (xar study export STUDY [--out FILE])")
    study.add_argument("folder", metavar="RUN|export", help="the run folder to build the study "
                       "from; or 'export', then the study folder")
    study.add_argument("study", nargs="?", metavar="STUDY", help="with export: the study folder")
    study.add_argument("--out", help="prepare: the study folder to create (new or empty); "
                       "export: the CSV file to write (default STUDY/answers.csv)")
    study.add_argument("--participants", type=int, default=24, help="how many participants "
                       "(a multiple of the number of conditions; default 24)")
    study.add_argument("--design", default="latin-square", help="latin-square (default) or "
                       "random: who sees which scenario under which condition")
    study.add_argument("--medium", default="both", help="what an explanation shows: panels, "
                       "sentence or both (default)")
    study.add_argument("--scenarios", help="the scenario ids to show, comma-separated "
                       "(default: every scenario with a user model)")
    study.add_argument("--seed", type=int, default=0, help="seeds the maps' order and the "
                       "random design (default 0)")


def _add_sweep_parser(commands) -> None:
    """``xar sweep MANIFEST --seeds 0-19`` and ``xar sweep --aggregate DIR``."""
    sweep = commands.add_parser("sweep", help="run a manifest over seeds and settings as Ray "
                                "tasks, and aggregate the runs (sweep.json, sweep.html)")
    sweep.add_argument("manifest", nargs="?", help="the manifest to sweep")
    sweep.add_argument("--seeds", default="0-4", help="root seeds, e.g. 0-19 or 0,3,5-7 "
                       "(default 0-4)")
    sweep.add_argument("--set", action="append", default=[], metavar="FIELD=V1,V2",
                       help="a manifest field and its values, e.g. training.ent_coef=0.01,0.03; "
                       "repeat for more fields (every combination runs)")
    sweep.add_argument("--out", help="the sweep's folder (default runs/sweep-MANIFEST)")
    sweep.add_argument("--address", help="a Ray cluster to run on: auto, HOST:PORT or "
                       "ray://HOST:PORT (default: a local Ray on this machine)")
    sweep.add_argument("--cpus", type=int, help="CPUs of the local Ray (default: all); one run "
                       "a CPU")
    sweep.add_argument("--aggregate", metavar="DIR", help="only rebuild DIR's sweep.json and "
                       "sweep.html from its finished runs")


def _add_serve_parser(commands) -> None:
    """``xar serve FOLDER... [--host HOST] [--port PORT]``."""
    serve = commands.add_parser("serve", help="the ask page and report of run folders, and "
                                "the pages of user studies, on a local web server")
    serve.add_argument("runs", nargs="+", metavar="FOLDER", help="run folders and study "
                       "folders (xar study) to serve")
    serve.add_argument("--host", default="127.0.0.1", help="address to bind (default "
                       "127.0.0.1: this machine only)")
    serve.add_argument("--port", type=int, default=8000)


def _run(args) -> int:
    from xar_pipeline.run import load_manifest, run_experiment

    manifest = load_manifest(args.manifest)
    result = run_experiment(manifest, args.out, log=lambda m: print(m, file=sys.stderr),
                            force=args.force)
    for line in result.summary:
        print(line)
    print(f"wrote {result.out_dir / 'results.json'}")
    if result.warning is not None:  # last, where a person looks: an agent that did not learn
        print(f"warning: {result.warning}")
    return 0


def _validate(args) -> int:
    from xar_pipeline.run import load_manifest

    manifest = load_manifest(args.manifest)
    print(f"{args.manifest}: valid ({manifest.env.id} experiment "
          f"{manifest.name!r})")
    return 0


def _compare(args) -> int:
    from xar_pipeline.world_model import compare_world_models, load_world_model

    differences = compare_world_models(load_world_model(args.first), load_world_model(args.second))
    for difference in differences:
        print(json.dumps(difference.to_dict()))
    print(f"{len(differences)} transitions differ", file=sys.stderr)
    return 0


def _analyze(args) -> int:
    from pathlib import Path

    from xar_pipeline._files import write_json
    from xar_pipeline.errors import AnswersError
    from xar_pipeline.evaluation.analyze import analyze_answers, format_analysis, read_answers

    if args.out is not None and Path(args.out).exists() and not Path(args.out).is_dir():
        raise AnswersError(f"--out: got {args.out!r}, which is a file; allowed: a folder "
                           "(created if missing)")
    analysis = analyze_answers(read_answers(args.answers))
    for line in format_analysis(analysis):
        print(line)
    if args.out is not None:
        try:
            written = write_json(Path(args.out) / "analysis.json", analysis)
        except OSError as exc:
            raise AnswersError(f"--out: cannot write {args.out!r} ({exc.strerror}); allowed: "
                               "a folder you can write to (created if missing)") from None
        print(f"wrote {written}")
    return 0


def _ask(args) -> int:
    from xar_pipeline.ask import open_run

    asker = open_run(args.run)
    if args.question is not None:
        _print_answer(asker.ask(args.question, args.scenario, args.condition, args.session),
                      args.json)
        return 0
    failed = 0
    for line in sys.stdin:  # one question a line; a refused one is said, the next asked
        if not line.strip():
            continue
        try:
            _print_answer(asker.ask(line.strip(), args.scenario, args.condition, args.session),
                          args.json)
        except XarError as exc:  # a refused question: said, and the next one asked
            print(f"xar: error: {printable(str(exc))}", file=sys.stderr)
            failed += 1
        sys.stdout.flush()
    return 2 if failed else 0


def _print_answer(answer, as_json: bool) -> None:
    if as_json:
        print(json.dumps(answer.to_dict()))
        return
    for line in answer.lines():
        print(line)


def _study(args) -> int:
    from xar_pipeline.errors import StudyError

    if args.folder == "export":
        from xar_pipeline.user_study.study import Study

        if args.study is None:
            raise StudyError("xar study export: give the study folder (xar study export STUDY)")
        path, rows, in_progress = Study(args.study, serving=False).export(args.out)
        unfinished = (f", {in_progress} of a scenario still in progress (ratings not all "
                      "given yet)" if in_progress else "")
        print(f"wrote {path} ({rows} rows{unfinished}); analyse it with xar analyze {path}")
        return 0
    from xar_pipeline.user_study.prepare import prepare_study

    if args.study is not None:
        raise StudyError(f"xar study: got {args.study!r} after the run folder; prepare with "
                         "xar study RUN --out STUDY, export with xar study export STUDY")
    if args.out is None:
        raise StudyError("--out: missing; give the study folder to create (xar study RUN "
                         "--out STUDY)")
    scenarios = None if args.scenarios is None else [
        name.strip() for name in args.scenarios.split(",")]
    out = prepare_study(args.folder, args.out, args.participants, args.design, args.medium,
                        args.seed, scenarios)
    print(f"wrote {out}: {args.participants} participants ({out / 'schedule.csv'}, with their "
          f"codes), questions in {out / 'questionnaire.yaml'}; serve it with xar serve {out}")
    return 0


def _sweep(args) -> int:
    from pathlib import Path

    from xar_pipeline.sweep.plan import SweepError, parse_seeds, parse_setting
    from xar_pipeline.sweep.run import aggregate_folder, run_sweep

    if args.aggregate is not None:
        if args.manifest is not None or args.set or args.out is not None:
            raise SweepError("--aggregate DIR rebuilds the figures of the runs DIR holds; give "
                             "no manifest, --set or --out with it")
        summary = aggregate_folder(Path(args.aggregate))
        print(f"wrote {Path(args.aggregate) / 'sweep.html'} ({summary['finished']} of "
              f"{summary['runs']} runs finished)")
        return 0
    if args.manifest is None:
        raise SweepError("give the manifest to sweep (xar sweep MANIFEST --seeds 0-4), or "
                         "--aggregate DIR")
    if args.cpus is not None and args.cpus < 1:
        raise SweepError(f"--cpus: got {args.cpus}; allowed: 1 or more")
    out = Path(args.out or f"runs/sweep-{Path(args.manifest).stem}")
    result = run_sweep(Path(args.manifest), parse_seeds(args.seeds),
                       [parse_setting(text) for text in args.set], out, args.address,
                       args.cpus, log=lambda m: print(m, file=sys.stderr))
    print(f"{len(result.jobs)} runs ({result.skipped} finished before), "
          f"{len(result.failed)} failed, in {result.seconds:.0f} s; wrote {out / 'sweep.html'}")
    for name, error in result.failed.items():
        print(f"failed: {name}: {error} (its log: {out / 'logs' / name}.log)")
    return 1 if result.failed else 0


def _serve(args) -> int:
    from xar_pipeline.ask.server import serve

    serve(args.runs, host=args.host, port=args.port)
    return 0


COMMANDS = {"run": _run, "validate": _validate, "compare": _compare, "analyze": _analyze,
            "ask": _ask, "study": _study, "sweep": _sweep, "serve": _serve}

if __name__ == "__main__":
    sys.exit(main())
