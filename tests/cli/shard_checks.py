#!/usr/bin/env python3
"""Shards and merge (`--shard K/N`, `starsim merge`) on the real binary, without a cluster.

  merge_sweep    4 shards side by side (1 and 2 threads) + merge == the local sweep, byte for byte;
                 so do 3 shards, and the shard folders given one by one in another order
  merge_regress  regress shards + merge print the local run's report and JUnit XML byte for byte;
                 merge --update writes the baseline a local --update writes
  kill_resume    a shard killed (SIGKILL) mid-way: merge refuses naming it, a rerun without
                 --resume is refused, --resume runs only the rest; SIGTERM exits 143 keeping
                 the committed tasks; the merged folder is still the local one
  refusals       merge refuses, in one line and exit 2, shards of different jobs (--set, base
                 scenario, version), a shard given twice, a missing shard, a changed sweep file,
                 regress options on sweep shards; a shard folder of another shard is not reused
  slurm_scripts  --slurm writes array/merge/submit scripts: K from SLURM_ARRAY_TASK_ID, --array=1-N%T,
                 MaxArraySize (from a stand-in scontrol) respected, sbatch options passed, its own
                 options refused, absolute paths, other jobs' shard folders refused

usage: shard_checks.py STARSIM_CLI SOURCE_DIR WORK_DIR [TEST ...]
"""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import sweep_checks
from cli_common import check, run_named, tree_diff, write

CLI = SRC = WORK = None

SWEEP = sweep_checks.SWEEP  # a 2-replicate fill-factor sweep of 5 runs: {frames} per position, {n} points

STUDY = """[regress]
replicates = 3

[sweep]
base = "builtin:hu2017"
runs = ["centre_x", "cal_x_uy0125", "cal_x_uy0375", "cal_x_uy0625", "cal_x_uy0875"]
set = ["microstep.frames_per_position=3"]

[[sweep.axis]]
key = "detector.fill_x"
values = [{a}, 0.9]
"""


def run(args, cwd, env=None):
    return subprocess.run([CLI] + args, cwd=cwd, capture_output=True, text=True, stdin=subprocess.DEVNULL, env=env)


def one_line_refusal(r, what, needle):
    lines = r.stderr.strip().splitlines()
    check(r.returncode == 2 and len(lines) == 1 and needle in r.stderr,
          f"{what}: want exit 2 and one line with {needle!r}, got {r.returncode}: {r.stderr!r}")


def shards_side_by_side(d, args, n, out_of, threads=(1, 2)):
    ps = [subprocess.Popen([CLI] + args + ["--shard", f"{k}/{n}", "--out", out_of(k), "-q",
                                           "--threads", str(threads[k % len(threads)])],
                           cwd=d, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
          for k in range(1, n + 1)]
    for k, p in enumerate(ps, 1):
        _, err = p.communicate()
        check(p.returncode == 0, f"shard {k}/{n} failed: {err}")


def test_merge_sweep():
    d = os.path.join(WORK, "merge_sweep")
    os.makedirs(d)
    write(os.path.join(d, "s.toml"), SWEEP.format(frames=3, n=7))
    r = run(["sweep", "s.toml", "--out", "ref", "-q"], d)
    check(r.returncode == 0, f"merge_sweep: local run failed: {r.stderr}")
    shards_side_by_side(d, ["sweep", "s.toml"], 4, lambda k: f"w4/shard-{k}")
    r = run(["merge", "w4", "--out", "m4"], d)
    check(r.returncode == 0, f"merge_sweep: merge failed: {r.stderr}")
    ref_summary = run(["sweep", "s.toml", "--out", "ref2"], d).stdout
    check(r.stdout == ref_summary, "merge_sweep: merge printed another summary than the local run")
    dd = tree_diff(os.path.join(d, "ref"), os.path.join(d, "m4"))
    check(dd == [], f"merge_sweep: 4 shards + merge differ from the local run in {dd}")
    shards_side_by_side(d, ["sweep", "s.toml"], 3, lambda k: f"w3/s{k}", threads=(2,))
    r = run(["merge", "w3/s3", "w3/s1", "w3/s2", "--out", "m3", "-q"], d)
    check(r.returncode == 0, f"merge_sweep: merge of 3 listed shards failed: {r.stderr}")
    dd = tree_diff(os.path.join(d, "ref"), os.path.join(d, "m3"))
    check(dd == [], f"merge_sweep: 3 shards + merge differ from the local run in {dd}")
    r = run(["merge", "w4", "--out", "m4", "-q"], d)
    check(r.returncode == 0 and tree_diff(os.path.join(d, "ref"), os.path.join(d, "m4")) == [],
          f"merge_sweep: merging again into the same folder: {r.stderr}")
    owned = [len(os.listdir(os.path.join(d, "w4", f"shard-{k}", "points", "s"))) for k in range(1, 5)]
    check(sorted(owned) == [3, 3, 4, 4], f"merge_sweep: 14 tasks over 4 shards as {owned}, want 4, 4, 3, 3")
    print(f"merge_sweep: 4 shards ({owned} tasks) and 3 shards, each merged: byte-identical to the local sweep")


def test_merge_regress():
    d = os.path.join(WORK, "merge_regress")
    os.makedirs(d)
    for name, a in (("a", 0.7), ("b", 0.6)):
        write(os.path.join(d, f"{name}.toml"), STUDY.format(a=a))
    r = run(["regress", "a.toml", "b.toml", "--update", "-q"], d)
    check(r.returncode == 0, f"merge_regress: making the baselines failed: {r.stderr}")
    local = run(["regress", "a.toml", "b.toml", "--junit", "local.xml"], d)
    check(local.returncode == 0, f"merge_regress: local regress failed: {local.stderr}")
    shards_side_by_side(d, ["regress", "a.toml", "b.toml"], 5, lambda k: f"w/shard-{k}")
    r = run(["merge", "w", "--junit", "merged.xml"], d)
    check(r.returncode == 0 and r.stdout == local.stdout,
          f"merge_regress: merge's report differs from the local run's: {r.returncode} {r.stderr}\n{r.stdout}")
    with open(os.path.join(d, "local.xml"), "rb") as f1, open(os.path.join(d, "merged.xml"), "rb") as f2:
        check(f1.read() == f2.read(), "merge_regress: JUnit XML of merge and local run differ")
    with open(os.path.join(d, "a.baseline.toml")) as f:
        before = f.read()
    os.remove(os.path.join(d, "a.baseline.toml"))
    r = run(["merge", "w", "--update", "-q"], d)
    check(r.returncode == 0, f"merge_regress: merge --update failed: {r.stderr}")
    with open(os.path.join(d, "a.baseline.toml")) as f:
        check(f.read() == before, "merge_regress: merge --update wrote another baseline than regress --update")
    # A regression found through shards: exit 3, as locally.
    shards_side_by_side(d, ["regress", "a.toml", "--set", "detector.fill_y=0.6"], 2, lambda k: f"p/{k}")
    r = run(["merge", "p"], d)
    local = run(["regress", "a.toml", "--set", "detector.fill_y=0.6"], d)
    check(r.returncode == 3 and local.returncode == 3 and r.stdout == local.stdout,
          f"merge_regress: a perturbed study: merge exit {r.returncode}, local {local.returncode}, reports "
          f"{'equal' if r.stdout == local.stdout else 'differ'}")
    print("merge_regress: report, JUnit XML, --update baseline and a regression's exit 3 equal the local run's")


def shard_points(d, folder):
    p = os.path.join(d, folder, "points", "s")
    return [n for n in os.listdir(p) if n.endswith(".json")] if os.path.isdir(p) else []


def test_kill_resume():
    d = os.path.join(WORK, "kill_resume")
    os.makedirs(d)
    write(os.path.join(d, "s.toml"), SWEEP.format(frames=8, n=12))
    r = run(["sweep", "s.toml", "--out", "ref", "-q"], d)
    check(r.returncode == 0, f"kill_resume: local run failed: {r.stderr}")
    for k in (2, 3):
        r = run(["sweep", "s.toml", "--shard", f"{k}/3", "--out", f"w/{k}", "-q"], d)
        check(r.returncode == 0, f"kill_resume: shard {k} failed: {r.stderr}")
    owned = 8
    done = 0
    for attempt in range(5):
        shutil.rmtree(os.path.join(d, "w", "1"), ignore_errors=True)
        p = subprocess.Popen([CLI, "sweep", "s.toml", "--shard", "1/3", "--out", "w/1", "-q", "--threads", "1"], cwd=d,
                             stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        while p.poll() is None and len(shard_points(d, "w/1")) < 2:
            time.sleep(0.002)
        p.send_signal(signal.SIGKILL)
        p.wait()
        done = len(shard_points(d, "w/1"))
        if p.returncode == -signal.SIGKILL and 0 < done < owned:
            break
    check(0 < done < owned, f"kill_resume: {done} of {owned} tasks after the kill")
    r = run(["merge", "w", "--out", "m"], d)
    one_line_refusal(r, "kill_resume: merge of an incomplete shard", "shard 1 (")
    check("--resume" in r.stderr and not os.path.exists(os.path.join(d, "m")),
          f"kill_resume: the refusal does not say how to finish, or wrote a folder: {r.stderr!r}")
    r = run(["sweep", "s.toml", "--shard", "1/3", "--out", "w/1"], d)
    one_line_refusal(r, "kill_resume: a rerun without --resume", "--resume")
    r = run(["sweep", "s.toml", "--shard", "1/3", "--out", "w/1", "--resume"], d)
    m = re.search(r"\((\d+) run, (\d+) resumed\)", r.stdout)
    check(r.returncode == 0 and m and int(m.group(2)) == done and int(m.group(1)) == owned - done,
          f"kill_resume: --resume: want {owned - done} run and {done} resumed: {r.stdout!r} {r.stderr!r}")
    r = run(["merge", "w", "--out", "m", "-q"], d)
    dd = tree_diff(os.path.join(d, "ref"), os.path.join(d, "m"))
    check(r.returncode == 0 and dd == [], f"kill_resume: merged after resume differs in {dd}: {r.stderr}")
    # SIGTERM (scancel, preemption): exit 143, one line, committed tasks kept.
    for attempt in range(5):
        shutil.rmtree(os.path.join(d, "t"), ignore_errors=True)
        p = subprocess.Popen([CLI, "sweep", "s.toml", "--shard", "1/3", "--out", "t", "-q", "--threads", "1"], cwd=d,
                             stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        while p.poll() is None and len(shard_points(d, "t")) < 2:
            time.sleep(0.002)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate()
        if p.returncode == 143:
            break
    kept = len(shard_points(d, "t"))
    check(p.returncode == 143 and "committed tasks are kept" in err and len(err.strip().splitlines()) == 1,
          f"kill_resume: SIGTERM: exit {p.returncode}, stderr {err!r}")
    check(0 < kept < owned, f"kill_resume: {kept} tasks kept after SIGTERM")
    print(f"kill_resume: SIGKILL after {done} of {owned} tasks, merge refused, --resume ran {owned - done}: "
          f"byte-identical; SIGTERM exits 143 keeping {kept}")


def test_refusals():
    d = os.path.join(WORK, "refusals")
    os.makedirs(d)
    write(os.path.join(d, "s.toml"), SWEEP.format(frames=2, n=4))
    for k in (1, 2):
        r = run(["sweep", "s.toml", "--shard", f"{k}/2", "--out", f"w/{k}", "-q"], d)
        check(r.returncode == 0, f"refusals: shard {k} failed: {r.stderr}")
    r = run(["sweep", "s.toml", "--shard", "2/2", "--out", "other/2", "--set", "detector.read_noise_e=20", "-q"], d)
    check(r.returncode == 0, f"refusals: shard with --set failed: {r.stderr}")
    one_line_refusal(run(["merge", "w/1", "other/2", "--out", "m"], d), "refusals: --set on one shard",
                     "differ in the --set/--unset")
    one_line_refusal(run(["merge", "w/1", "--out", "m"], d), "refusals: a missing shard", "shard 2 of 2 is missing")
    shutil.copytree(os.path.join(d, "w", "1"), os.path.join(d, "dup"))
    one_line_refusal(run(["merge", "w", "dup", "--out", "m"], d), "refusals: a shard twice", "given twice")
    one_line_refusal(run(["merge", "w", "--junit", "j.xml"], d), "refusals: --junit on sweep shards", "regress")
    one_line_refusal(run(["merge", "w"], d), "refusals: no --out", "--out RESULT is required")
    one_line_refusal(run(["merge", "nowhere", "--out", "m"], d), "refusals: no such folder", "no such folder")
    os.makedirs(os.path.join(d, "empty"))
    one_line_refusal(run(["merge", "empty", "--out", "m"], d), "refusals: not shards", "neither a shard folder")
    # Another base scenario: the fingerprints differ.
    write(os.path.join(d, "base.toml"), run(["microstep", "--print-default"], d).stdout)
    write(os.path.join(d, "t.toml"), SWEEP.format(frames=2, n=4).replace('"builtin:hu2017"', '"base.toml"'))
    r = run(["sweep", "t.toml", "--shard", "1/2", "--out", "t/1", "-q"], d)
    check(r.returncode == 0, f"refusals: shard of t.toml failed: {r.stderr}")
    with open(os.path.join(d, "base.toml"), "a") as f:
        f.write("# edited\n")
    r = run(["sweep", "t.toml", "--shard", "2/2", "--out", "t/2", "-q"], d)
    one_line_refusal(run(["merge", "t", "--out", "m"], d), "refusals: a base scenario edited between shards",
                     "study contents")
    r = run(["sweep", "t.toml", "--shard", "1/2", "--out", "t/1", "-q", "--resume"], d)
    one_line_refusal(r, "refusals: resuming a shard after its base changed", "differs in its study contents")
    r = run(["sweep", "t.toml", "--shard", "1/2", "--out", "t/1", "-q", "--force"], d)
    check(r.returncode == 0, f"refusals: --force did not start the shard over: {r.stderr}")
    with open(os.path.join(d, "base.toml"), "a") as f:
        f.write("# edited again\n")
    one_line_refusal(run(["merge", "t", "--out", "m"], d), "refusals: a base scenario edited after the shards",
                     "changed since the shards ran")
    # Another version or build.
    shutil.copytree(os.path.join(d, "w"), os.path.join(d, "v"))
    p = os.path.join(d, "v", "1", "shard.json")
    with open(p) as f:
        j = json.load(f)
    j["version"] = "0.0.9 build 0000000000000000"
    write(p, json.dumps(j))
    one_line_refusal(run(["merge", "v", "--out", "m"], d), "refusals: another version", "made by starsim 0.0.9")
    # A shard folder is not reused for another shard.
    one_line_refusal(run(["sweep", "s.toml", "--shard", "2/2", "--out", "w/1", "--resume"], d),
                     "refusals: a folder of shard 1 given to shard 2", "shard index")
    check(not os.path.exists(os.path.join(d, "m")), "refusals: a refused merge wrote its --out folder")
    print("refusals: other jobs (--set, base, version), duplicates, missing shards, changed files, wrong options: "
          "exit 2 in one line, nothing written")


def test_slurm_scripts():
    d = os.path.join(WORK, "slurm_scripts")
    os.makedirs(os.path.join(d, "bin"))
    write(os.path.join(d, "s.toml"), SWEEP.format(frames=2, n=9))
    fake = os.path.join(d, "bin", "scontrol")
    write(fake, "#!/bin/sh\necho 'MaxArraySize            = 5'\n")
    os.chmod(fake, 0o755)
    env = dict(os.environ, PATH=os.path.join(d, "bin") + ":/usr/bin:/bin")
    r = run(["sweep", "s.toml", "--slurm", "work", "--out", "result", "--shards", "8", "--throttle", "2",
             "--sbatch=--partition=long", "--sbatch=--time=1:00:00", "--threads", "2"], d, env)
    check(r.returncode == 0, f"slurm_scripts: --slurm failed: {r.stderr}")
    check("MaxArraySize (5): using 4" in r.stderr, f"slurm_scripts: MaxArraySize not respected: {r.stderr!r}")
    with open(os.path.join(d, "work", "array.sbatch")) as f:
        array = f.read()
    with open(os.path.join(d, "work", "merge.sbatch")) as f:
        merge = f.read()
    with open(os.path.join(d, "work", "submit.sh")) as f:
        submit = f.read()
    for want in ("#SBATCH --array=1-4%2\n", "#SBATCH --cpus-per-task=2\n", "#SBATCH --partition=long\n",
                 "#SBATCH --time=1:00:00\n", "#SBATCH --requeue\n", "SLURM_ARRAY_TASK_ID", '--shard "$k/4"',
                 f"--out '{d}/work'/shard-\"$k\" --resume --threads 2", f"cd '{d}'", "scontrol requeue"):
        check(want in array, f"slurm_scripts: array.sbatch lacks {want!r}")
    check(f"merge '{d}/work' '--out' '{d}/result'" in merge, f"slurm_scripts: merge.sbatch: {merge!r}")
    check("--dependency=afterany:" in submit, "slurm_scripts: submit.sh has no afterany dependency")
    for script in ("array.sbatch", "merge.sbatch", "submit.sh"):
        r = subprocess.run(["bash", "-n", os.path.join(d, "work", script)], capture_output=True, text=True)
        check(r.returncode == 0, f"slurm_scripts: {script} is not valid bash: {r.stderr}")
    # The array task's command line, run by hand as task 3 would, is a shard of the job.
    line = [ln for ln in array.splitlines() if "--shard" in ln][0]
    cmd = line.replace('"$k/4"', "3/4").replace('shard-"$k"', "shard-3").rstrip(" &")
    r = subprocess.run(["bash", "-c", cmd], cwd=d, capture_output=True, text=True)
    check(r.returncode == 0 and "shard 3/4: 4 of 18 tasks" in r.stdout, f"slurm_scripts: task 3's command: {r.stdout!r} {r.stderr!r}")
    one_line_refusal(run(["sweep", "s.toml", "--slurm", "work2", "--out", "r", "--sbatch=--array=1-9"], d, env),
                     "slurm_scripts: --sbatch --array", "starsim writes --array itself")
    one_line_refusal(run(["sweep", "s.toml", "--slurm", "work2"], d, env), "slurm_scripts: no --out",
                     "--out RESULT is required")
    one_line_refusal(run(["sweep", "s.toml", "--slurm", "work2", "--out", "r", "--shard", "1/2"], d, env),
                     "slurm_scripts: --slurm with --shard", "give one")
    one_line_refusal(run(["sweep", "s.toml", "--out", "r", "--throttle", "2"], d, env),
                     "slurm_scripts: --throttle without --slurm", "give --slurm WORK too")
    one_line_refusal(run(["sweep", "s.toml", "--slurm", "my work", "--out", "r"], d, env),
                     "slurm_scripts: a path with a space", "without spaces")
    # Shard folders of another job in WORK: refused; --force removes them.
    write(os.path.join(d, "u.toml"), SWEEP.format(frames=2, n=5))
    r = run(["sweep", "u.toml", "--slurm", "work", "--out", "result"], d, env)
    one_line_refusal(r, "slurm_scripts: WORK holding another job's shards", "a shard folder of another job")
    r = run(["sweep", "u.toml", "--slurm", "work", "--out", "result", "--force", "-q"], d, env)
    check(r.returncode == 0 and not os.path.exists(os.path.join(d, "work", "shard-3")),
          f"slurm_scripts: --force did not remove the other job's shards: {r.stderr}")
    # Regress: the merge job gets --junit as an absolute path; no scontrol: a warning, Slurm's default.
    write(os.path.join(d, "a.toml"), STUDY.format(a=0.7))
    r = run(["regress", "a.toml", "--update", "-q"], d)
    env2 = dict(os.environ, PATH="/usr/bin:/bin") if not shutil.which("scontrol", path="/usr/bin:/bin") else env
    r = run(["regress", "a.toml", "--slurm", "rw", "--junit", "r.xml", "--shards", "3"], d, env2)
    check(r.returncode == 0, f"slurm_scripts: regress --slurm failed: {r.stderr}")
    with open(os.path.join(d, "rw", "merge.sbatch")) as f:
        check(f"'--junit' '{d}/r.xml'" in f.read(), "slurm_scripts: regress merge.sbatch lacks the absolute --junit")
    if env2 is not env:
        check("assuming MaxArraySize = 1001" in r.stderr, f"slurm_scripts: no warning without scontrol: {r.stderr!r}")
    print("slurm_scripts: scripts valid, --array=1-N%T within MaxArraySize, options passed and refused as documented")


TESTS = {"merge_sweep": test_merge_sweep, "merge_regress": test_merge_regress, "kill_resume": test_kill_resume,
         "refusals": test_refusals, "slurm_scripts": test_slurm_scripts}


def main():
    global CLI, SRC, WORK
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    CLI, SRC, WORK = os.path.abspath(sys.argv[1]), sys.argv[2], os.path.abspath(sys.argv[3])
    return run_named(TESTS, WORK, sys.argv[4:])


if __name__ == "__main__":
    sys.exit(main())
