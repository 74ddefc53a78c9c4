"""``xar sweep``'s plan, without Ray: the seeds and ``--set`` values it reads, the jobs and
run folders it plans from a manifest, when a job counts as finished, and the CLI's refusals
(one line ``xar: error: ...``, exit 2, before any Ray is started)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from xar_pipeline import __version__
from xar_pipeline.errors import ManifestError
from xar_pipeline.sweep.plan import (MAX_JOBS, SweepError, job_name, parse_seeds,
                                     parse_setting, plan_sweep)

from tests.tiny_manifest import write_tiny

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "experiments" / "paper.yaml"


# --- --seeds ---------------------------------------------------------------------------------

@pytest.mark.parametrize("text, seeds", [
    ("0-4", [0, 1, 2, 3, 4]),
    ("0,3,5-7", [0, 3, 5, 6, 7]),
    ("7", [7]),
    ("3-3", [3]),
    (" 2 , 0-1 ", [2, 0, 1]),            # spaces around parts; the order given is kept
    ("1,1,0-2,2", [1, 0, 2]),           # a seed given twice runs once
    ("0-9999", list(range(MAX_JOBS))),  # the largest range allowed
])
def test_parse_seeds(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize("text, message", [
    ("a", r"--seeds: got 'a'; allowed: seeds and ranges, e\.g\. 0-19 or 0,3,5-7"),
    ("", r"--seeds: got ''"),
    ("1,,2", r"--seeds: got '1,,2'"),
    ("-1", r"--seeds: got '-1'"),
    ("1.5", r"--seeds: got '1\.5'"),
    ("0-", r"--seeds: got '0-'"),
    ("5-2", r"--seeds: 5-2: allowed: a range low-high with low <= high"),
    ("0-99999", r"--seeds: 0-99999: .*at most 10,000 seeds"),
    ("0-999999999", r"at most 10,000 seeds"),
    ("1234567890", r"--seeds: got '1234567890'"),  # more than 9 digits
])
def test_parse_seeds_refuses(text, message):
    with pytest.raises(SweepError, match=message):
        parse_seeds(text)


def test_parse_seeds_refuses_too_many_seeds_in_all_and_fast():
    """Ranges of 10,000 seeds each are allowed one by one; together they are more seeds than
    a sweep may run, which must be said at once (not after a dedupe that is quadratic in the
    number of seeds: ten such ranges took a minute, a hundred would take hours)."""
    started = time.perf_counter()
    with pytest.raises(SweepError, match="10,000"):
        parse_seeds("0-9999,10000-19999")
    assert time.perf_counter() - started < 2.0


# --- --set -----------------------------------------------------------------------------------

@pytest.mark.parametrize("text, parsed", [
    ("training.ent_coef=0.01,0.03", ("training.ent_coef", [0.01, 0.03])),
    ("training.total_timesteps=1000,20000", ("training.total_timesteps", [1000, 20000])),
    ("training.net_arch=[64,64],[128,128]", ("training.net_arch", [[64, 64], [128, 128]])),
    ("training.net_arch=[64, 64]", ("training.net_arch", [[64, 64]])),
    ("env.x=true,false,yes", ("env.x", [True, False, True])),  # as YAML (1.1) reads them
    ("training.algorithm=ppo", ("training.algorithm", ["ppo"])),
    ("env.observation=symbolic,egocentric", ("env.observation", ["symbolic", "egocentric"])),
    ("a.b={x: 1}", ("a.b", [{"x": 1}])),
    (" training.gamma = 0.9 , 0.99 ", ("training.gamma", [0.9, 0.99])),
    ("seed=1", ("seed", [1])),
    ("x.y=1e-3", ("x.y", ["1e-3"])),  # PyYAML reads 1e-3 as a text, as a manifest would
])
def test_parse_setting(text, parsed):
    assert parse_setting(text) == parsed


@pytest.mark.parametrize("text, message", [
    ("x", r"--set: got 'x'; allowed: FIELD=VALUE\[,VALUE\.\.\.\], e\.g\. training\.ent_coef"),
    ("=1", r"--set: got '=1'; allowed: FIELD=VALUE"),
    ("a.b=", r"--set: got 'a\.b='; allowed: FIELD=VALUE"),
    ("a.b=  ", r"--set: got 'a\.b=  '"),
    ("a..b=1", r"--set: got 'a\.\.b=1'"),
    ("1a.b=1", r"--set: got '1a\.b=1'"),
    ("a-b=1", r"--set: got 'a-b=1'"),
    ("a.b=1,,2", r"--set: an empty value in '1,,2'"),
    ("a.b=1,", r"--set: an empty value"),
    ("a.b=[1,", r"--set a\.b: value '\[1,': not valid YAML: line 1, column 4"),
    ("a.b=: x", r"--set a\.b: value ': x': not valid YAML"),
    ("a.b={a: [}", r"--set a\.b: value '\{a: \[\}': not valid YAML"),
])
def test_parse_setting_refuses(text, message):
    with pytest.raises(SweepError, match=message):
        parse_setting(text)


def alias_bomb(levels: int) -> str:
    """A list of ``levels`` anchors, each nine aliases of the one before: 9**levels values."""
    anchors = ["&a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    anchors += [f"&a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, levels)]
    return f"[{', '.join(anchors)}]"


@pytest.mark.parametrize("text, message", [
    # issue 27, row 8: 8 levels took 56 s and 409 MB through yaml.safe_load
    ("training.net_arch=" + alias_bomb(8), r"^--set training\.net_arch: value '\[&a0 .*: line 1: "
     r"this value expands to more than 20000 values \(through aliases\)"),
    ("name=2001-12-14", r"^--set name: value '2001-12-14': line 1: a YAML date "
     r"\('2001-12-14'\); quote it for a text"),  # was a TypeError naming the folder
    ("name=!!binary aGVsbG8=", r"^--set name: .*: line 1: a YAML binary value; write the value "
     r"without its tag \(!!binary\)"),
    ("name=!!set {a: null}", r"^--set name: .*: line 1: a YAML set"),
    ("training.n_steps=" + "1" * 5000, r"^--set training\.n_steps: value '1111.*\(5000 "
     r"characters\): line 1: an integer of 5000 digits; allowed: at most 19$"),
    ("a.b=" + "[" * 3000, r"^--set a\.b: value '\[\[\[.*: line 1: nested more than 32 levels deep"),
    ("a.b={x: 1, x: 2}", r"^--set a\.b: value .*: line 1: key 'x' appears twice"),
])
def test_set_values_go_through_the_manifest_reader(text, message):
    started = time.perf_counter()
    with pytest.raises(SweepError, match=message) as refused:
        parse_setting(text)
    assert time.perf_counter() - started < 2.0
    assert "\n" not in str(refused.value) and len(str(refused.value)) < 300


# --- plan_sweep ------------------------------------------------------------------------------

@pytest.mark.slow
def test_plan_of_the_paper_manifest(tmp_path):
    settings = [parse_setting("training.ent_coef=0.01,0.03"),
                parse_setting("training.net_arch=[64,64],[128,128],[32]")]
    jobs = plan_sweep(PAPER, parse_seeds("0-4"), settings, tmp_path)
    assert len(jobs) == 2 * 3 * 5
    assert len({job.folder for job in jobs}) == len(jobs)
    # settings in the order given, the last field varying fastest; seeds within each
    first, last = jobs[0], jobs[-1]
    assert first.name == "training.ent_coef=0.01,training.net_arch=[64,64]/seed-0"
    assert first.folder == (tmp_path / "training.ent_coef=0.01,training.net_arch=[64,64]"
                            / "seed-0")
    assert last.name == "training.ent_coef=0.03,training.net_arch=[32]/seed-4"
    assert [job.seed for job in jobs[:5]] == [0, 1, 2, 3, 4]
    assert [job.setting.name for job in jobs[::5]] == [
        f"training.ent_coef={c},training.net_arch={a}"
        for c in ("0.01", "0.03") for a in ("[64,64]", "[128,128]", "[32]")]
    base = plan_sweep(PAPER, [0], [], tmp_path)[0].manifest
    for job in jobs:
        ent_coef, net_arch = (value for _, value in job.setting.values)
        assert job.manifest["seed"] == job.seed
        assert job.manifest["training"]["ent_coef"] == ent_coef
        assert list(job.manifest["training"]["net_arch"]) == net_arch
        assert job.name == job_name(job.setting, job.seed)
        # everything else as the manifest says
        rest = {k: v for k, v in job.manifest.items() if k not in ("seed", "training")}
        assert rest == {k: v for k, v in base.items() if k not in ("seed", "training")}
        assert {k: v for k, v in job.manifest["training"].items()
                if k not in ("ent_coef", "net_arch")} == {
            k: v for k, v in base["training"].items() if k not in ("ent_coef", "net_arch")}
    assert base["training"]["ent_coef"] == 0.03 and base["seed"] == 0  # paper.yaml's own


@pytest.mark.slow
def test_plan_of_seeds_alone(tmp_path):
    jobs = plan_sweep(PAPER, [3, 1], [], tmp_path / "out")
    assert [job.name for job in jobs] == ["seed-3", "seed-1"]
    assert [job.folder for job in jobs] == [tmp_path / "out" / f"seed-{s}" for s in (3, 1)]
    assert [job.manifest["seed"] for job in jobs] == [3, 1]
    assert jobs[0].setting.name == "default" and jobs[0].setting.values == ()
    # the manifest is the resolved one: defaults filled in, as results.json records it
    from xar_pipeline.run import load_manifest
    expected = load_manifest(PAPER).to_dict()
    assert {k: v for k, v in jobs[0].manifest.items() if k != "seed"} == {
        k: v for k, v in expected.items() if k != "seed"}


def test_a_typo_in_a_field_names_it_and_suggests_the_field(tmp_path):
    with pytest.raises(ManifestError, match=r"training\.ent_cof: unknown key \(did you mean "
                       r"'ent_coef'\?\)"):
        plan_sweep(PAPER, [0], [parse_setting("training.ent_cof=0.1")], tmp_path)
    with pytest.raises(ManifestError, match=r"traning: unknown key \(did you mean 'training'"):
        plan_sweep(PAPER, [0], [parse_setting("traning.ent_coef=0.1")], tmp_path)
    assert not any(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize("setting, message", [
    ("training.ent_coef=abc", r"training\.ent_coef: got 'abc' \(str\); expected a finite number"),
    ("training.ent_coef=0.01,abc", r"training\.ent_coef: got 'abc'"),  # the second value too
    ("env.size=x", r"env\.size: got 'x' \(str\); expected an integer"),
    ("env.size=99", r"env\.size: got 99; allowed: from 5 to 16"),
    ("training.net_arch=[64,0]", r"training\.net_arch\[1\]: got 0"),
])
def test_a_bad_value_names_the_field(tmp_path, setting, message):
    with pytest.raises(ManifestError, match=message):
        plan_sweep(PAPER, [0], [parse_setting(setting)], tmp_path)


def test_a_field_inside_a_value_that_is_not_a_section(tmp_path):
    with pytest.raises(SweepError, match=r"--set name\.x: name in .* is not a section"):
        plan_sweep(PAPER, [0], [parse_setting("name.x=1")], tmp_path)


def test_a_field_given_twice(tmp_path):
    twice = [parse_setting("training.ent_coef=0.01"), parse_setting("training.ent_coef=0.03")]
    with pytest.raises(SweepError, match=r"--set: a field given twice .*training\.ent_coef"):
        plan_sweep(PAPER, [0], twice, tmp_path)


def test_a_value_that_cannot_name_a_folder(tmp_path):
    with pytest.raises(SweepError, match=r"names the setting's folder"):
        plan_sweep(PAPER, [0], [parse_setting("name=a/../../b")], tmp_path)
    with pytest.raises(SweepError, match=r"names the setting's folder"):
        plan_sweep(PAPER, [0], [parse_setting("name=two words")], tmp_path)


def test_too_many_jobs_and_none(tmp_path):
    settings = [parse_setting("training.ent_coef=" + ",".join(f"0.0{i}" for i in range(1, 6))),
                parse_setting("training.gamma=0.9,0.99")]
    with pytest.raises(SweepError, match=r"the sweep has 10,010 runs; allowed: 1 to 10,000"):
        plan_sweep(PAPER, list(range(1001)), settings, tmp_path)
    with pytest.raises(SweepError, match=r"the sweep has 0 runs"):
        plan_sweep(PAPER, [], [], tmp_path)


def test_values_that_name_one_folder_are_not_two_jobs(tmp_path):
    """``0.1`` and ``0.10`` (or ``true`` and ``yes``) are one value: two jobs of it would be
    two Ray tasks writing one run folder at once. The plan must refuse them or run it once."""
    for text in ("training.ent_coef=0.1,0.10", "training.ent_coef=0.01,0.01"):
        try:
            jobs = plan_sweep(PAPER, [0, 1], [parse_setting(text)], tmp_path)
        except SweepError:
            continue
        folders = [job.folder for job in jobs]
        assert len(set(folders)) == len(folders), f"{text}: {[j.name for j in jobs]}"


def test_set_seed_cannot_override_the_seeds(tmp_path):
    """Each job's folder ``seed-N`` must hold a run of seed N: ``--set seed=7`` would run
    seed 7 in every seed's folder (the seeds are ``--seeds``). Refused, or the job's seed
    kept."""
    try:
        jobs = plan_sweep(PAPER, [0, 1], [parse_setting("seed=7")], tmp_path)
    except SweepError as exc:
        assert "seed" in str(exc)
        return
    assert [job.manifest["seed"] for job in jobs] == [job.seed for job in jobs]


def test_the_manifest_must_be_a_mapping(tmp_path):
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ManifestError, match="top level"):
        plan_sweep(tmp_path / "list.yaml", [0], [], tmp_path)


# --- Job.finished ----------------------------------------------------------------------------

def _write_results(folder: Path, **results) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.json").write_text(json.dumps(results), encoding="utf-8")


def test_job_finished(tmp_path):
    manifest = write_tiny(tmp_path / "tiny.yaml")
    job, other = plan_sweep(manifest, [0, 1], [], tmp_path / "out")
    assert not job.finished()                      # no folder
    job.folder.mkdir(parents=True)
    assert not job.finished()                      # no results.json
    (job.folder / "results.json").write_text("{", encoding="utf-8")
    assert not job.finished()                      # not JSON (a killed writer's, by hand)
    (job.folder / "results.json").write_text("[1, 2]", encoding="utf-8")
    assert not job.finished()                      # not a mapping
    _write_results(job.folder, manifest=other.manifest, xar_version=__version__)
    assert not job.finished()                      # another seed's run
    changed = plan_sweep(manifest, [0], [parse_setting("training.ent_coef=0.5")], tmp_path)[0]
    _write_results(job.folder, manifest=changed.manifest, xar_version=__version__)
    assert not job.finished()                      # another setting's run
    _write_results(job.folder, manifest=job.manifest, xar_version="0.0.0-another")
    assert not job.finished()                      # another xar
    _write_results(job.folder, manifest=job.manifest)
    assert not job.finished()                      # no version recorded
    _write_results(job.folder, manifest=job.manifest, xar_version=__version__, policy={})
    assert job.finished()                          # JSON round trip included
    assert not other.finished()


def test_job_results_are_read_within_bounds(tmp_path, monkeypatch):
    """results.json is read by _files.read_json (issue 27): a FIFO, a link out of the run
    folder, a file over the bound or nested too deep is no finished run, at once."""
    import os

    from xar_pipeline.sweep import plan

    manifest = write_tiny(tmp_path / "tiny.yaml")
    (job,) = plan_sweep(manifest, [0], [], tmp_path / "out")
    _write_results(job.folder, manifest=job.manifest, xar_version=__version__)
    assert job.finished()
    monkeypatch.setattr(plan, "RESULTS_LIMIT", 100)
    assert not job.finished()                      # over the bound
    monkeypatch.undo()
    results = job.folder / "results.json"
    results.write_text("[" * 40 + "]" * 40)
    assert not job.finished()                      # nested deeper than JSON files xar writes
    elsewhere = tmp_path / "elsewhere.json"
    elsewhere.write_text(json.dumps({"manifest": job.manifest, "xar_version": __version__}))
    results.unlink()
    results.symlink_to(elsewhere)
    assert not job.finished()                      # a link out of the run folder
    results.unlink()
    os.mkfifo(results)
    started = time.perf_counter()
    assert not job.finished()                      # a FIFO: no wait for a writer
    assert time.perf_counter() - started < 2.0


def test_job_finished_sees_a_manifest_edited_after_the_run(tmp_path):
    manifest = write_tiny(tmp_path / "tiny.yaml")
    (job,) = plan_sweep(manifest, [0], [], tmp_path / "out")
    _write_results(job.folder, manifest=job.manifest, xar_version=__version__)
    assert job.finished()
    write_tiny(manifest, evaluation={"n_observers": 21, "attention": [1]})
    (edited,) = plan_sweep(manifest, [0], [], tmp_path / "out")
    assert edited.folder == job.folder and not edited.finished()


# --- the CLI's refusals ----------------------------------------------------------------------

def xar_without_ray(tmp_path: Path, *args) -> tuple[subprocess.CompletedProcess, bool]:
    """``xar ARGS`` in a subprocess as a user runs it; and whether ``ray`` was imported by
    the time it exited (a refusal must come before any Ray is started)."""
    flag = tmp_path / "ray-imported"
    code = ("import atexit, runpy, sys\n"
            f"atexit.register(lambda: open({str(flag)!r}, 'w').write(str('ray' in sys.modules)))\n"
            f"sys.argv = ['xar', *{[str(a) for a in args]!r}]\n"
            "runpy.run_module('xar_pipeline.cli', run_name='__main__')\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=tmp_path)
    return done, flag.read_text() == "True"


def _one_line_error(done: subprocess.CompletedProcess, message: str) -> None:
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert "Traceback" not in done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("xar: error: "), done.stderr
    assert message in lines[0], lines[0]
    assert done.stdout == ""


@pytest.mark.parametrize("args, message", [
    ((), "give the manifest to sweep (xar sweep MANIFEST --seeds 0-4), or --aggregate DIR"),
    (("{tiny}", "--cpus", "0"), "--cpus: got 0; allowed: 1 or more"),
    (("{tiny}", "--seeds", "5-2"), "--seeds: 5-2: allowed: a range low-high"),
    (("{tiny}", "--set", "training.ent_cof=0.1"),
     "training.ent_cof: unknown key (did you mean 'ent_coef'?)"),
    (("{tiny}", "--set", "training.ent_coef=abc"), "training.ent_coef: got 'abc'"),
    (("{tiny}", "--set", "name=2001-12-14"), "--set name: value '2001-12-14': line 1: a YAML "
     "date"),
    (("{tiny}", "--set", "training.net_arch=" + alias_bomb(8)), "expands to more than 20000"),
    (("{tiny}", "--aggregate", "{out}"), "--aggregate DIR rebuilds the figures of the runs DIR "
     "holds; give no manifest, --set or --out with it"),
    (("{missing}",), "missing.yaml"),
])
@pytest.mark.slow
def test_cli_refusals_are_one_line_before_ray(tmp_path, args, message):
    tiny = write_tiny(tmp_path / "tiny.yaml")
    out = tmp_path / "out"
    names = {"tiny": tiny, "out": out, "missing": tmp_path / "missing.yaml"}
    done, ray_imported = xar_without_ray(
        tmp_path, "sweep", *(a.format(**names) for a in args), "--out", out)
    _one_line_error(done, message)
    assert not ray_imported
    assert not out.exists()  # nothing planned, nothing written


@pytest.mark.slow
def test_cli_aggregate_of_a_folder_that_is_no_sweep(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "seed-0").mkdir()
    done, ray_imported = xar_without_ray(tmp_path, "sweep", "--aggregate", tmp_path / "runs")
    _one_line_error(done, f"{tmp_path / 'runs'}: no sweep plan xar wrote")
    assert "run the sweep into it first" in done.stderr
    assert not ray_imported
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["seed-0"]
    # a plan that is not xar's
    (tmp_path / "runs" / "sweep-plan.json").write_text('{"seeds": [0]}')
    done, _ = xar_without_ray(tmp_path, "sweep", "--aggregate", tmp_path / "runs")
    _one_line_error(done, "not a sweep plan xar wrote")


@pytest.mark.slow
def test_cli_all_finished_starts_no_ray(tmp_path):
    """A sweep whose every run is finished only aggregates: no Ray started, exit 0."""
    tiny = write_tiny(tmp_path / "tiny.yaml")
    jobs = plan_sweep(tiny, [0, 1], [], tmp_path / "out")
    for job in jobs:
        _write_results(job.folder, manifest=job.manifest, xar_version=__version__,
                       policy={"success_rate": 0.5 + job.seed / 4})
    done, _ = xar_without_ray(tmp_path, "sweep", tiny, "--seeds", "0-1", "--out",
                              tmp_path / "out")
    assert done.returncode == 0, done.stderr
    assert "ray: " not in done.stderr  # the line a started Ray prints
    assert "2 runs: 2 finished before, 0 to run" in done.stderr
    assert "2 runs (2 finished before), 0 failed" in done.stdout
    summary = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert summary["finished"] == 2
    assert summary["settings"]["default"]["metrics"]["policy"]["held-out success"]["values"] \
        == [0.5, 0.75]
    plan = json.loads((tmp_path / "out" / "sweep-plan.json").read_text())
    assert plan == {"jobs": [{"name": job.name, "seed": job.seed, "setting": [],
                              "manifest": job.manifest} for job in jobs]}
    # the manifest file edited afterwards: --aggregate still reads the runs as swept
    tiny.write_text(yaml.safe_dump({**yaml.safe_load(tiny.read_text()), "name": "edited"}))
    done, _ = xar_without_ray(tmp_path, "sweep", "--aggregate", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    assert "(2 of 2 runs finished)" in done.stdout
    # a second sweep of other seeds into the folder adds to its plan: 3 runs, 2 finished
    third = plan_sweep(write_tiny(tmp_path / "tiny2.yaml"), [2], [], tmp_path / "out")[0]
    _write_results(third.folder, manifest=third.manifest, xar_version=__version__,
                   policy={"success_rate": 1.0})
    done, _ = xar_without_ray(tmp_path, "sweep", tmp_path / "tiny2.yaml", "--seeds", "2",
                              "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert summary["runs"] == 3 and summary["finished"] == 3


@pytest.mark.slow
def test_cli_two_sweeps_into_one_folder_are_refused(tmp_path):
    """The folder is locked by the sweep running into it (flock on the folder itself)."""
    import fcntl
    import os

    tiny = write_tiny(tmp_path / "tiny.yaml")
    out = tmp_path / "out"
    out.mkdir()
    held = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        done, ray_imported = xar_without_ray(tmp_path, "sweep", tiny, "--seeds", "0",
                                             "--out", out)
    finally:
        os.close(held)
    _one_line_error(done, "another sweep is running into this folder")
    assert not ray_imported and list(out.iterdir()) == []
