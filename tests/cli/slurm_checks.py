#!/usr/bin/env python3
"""`starsim sweep --slurm` on a real single-node Slurm (scripts/slurm-local.sh), started and
stopped by this test (stopped also when a check fails; a ctest cleanup fixture stops it after a
timeout).

  array_merge   a sweep as a 4-task job array plus its dependent merge job: every task and the
                merge end COMPLETED with exit 0, and the merged folder is byte-identical to a
                local run of the same sweep
  kill_requeue  the same with --throttle 2: array task 1 is killed mid-way (scancel
                --signal=KILL on that index) after committing some tasks, then requeued
                (scontrol requeue); it resumes from its committed tasks (its log says how many),
                and the merged folder is again byte-identical to the local run

If Slurm cannot start here, one line says why and the test fails (STARSIM_SKIP_SLURM=1 turns
that into a skip, exit 77, for machines without root).

usage: slurm_checks.py STARSIM_CLI SOURCE_DIR WORK_DIR [TEST ...]
"""
import os
import re
import subprocess
import sys
import time

from cli_common import check, run_named, tree_diff, write

CLI = SRC = WORK = CLUSTER = None
ENV = dict(os.environ)

SWEEP = """[sweep]
title = "slurm"
base = "builtin:hu2017"
set = ["microstep.frames_per_position=6"]
replicates = 4

[[sweep.axis]]
key = "detector.fill_x"
linspace = [0.6, 1.0, 20]
"""
TASKS = 80


def sh(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, env=ENV, stdin=subprocess.DEVNULL, **kw)


def submit(d, work, result, extra=()):
    r = sh([CLI, "sweep", "s.toml", "--slurm", work, "--out", result, "--shards", "4", "-q"] + list(extra), cwd=d)
    check(r.returncode == 0, f"writing the scripts failed: {r.stderr}")
    r = sh(["bash", os.path.join(work, "submit.sh")], cwd=d)
    m = re.search(r"array job (\d+) \(4 tasks\), merge job (\d+)", r.stdout)
    check(r.returncode == 0 and m, f"submit.sh failed: {r.stdout!r} {r.stderr!r}")
    return (m.group(1), m.group(2)) if m else (None, None)


def wait_gone(jobs, timeout=600):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        r = sh(["squeue", "-h", "-j", ",".join(jobs), "-o", "%i %T"])
        if r.returncode == 0 and not r.stdout.strip():
            return True
        time.sleep(0.5)
    return False


def job_records(job):
    """(array task id or '', state, exit code) of every record of `job`."""
    r = sh(["scontrol", "-o", "show", "job", job])
    out = []
    for line in r.stdout.splitlines():
        task = re.search(r"ArrayTaskId=(\S+)", line)
        out.append((task.group(1) if task else "", re.search(r"JobState=(\S+)", line).group(1),
                    re.search(r"ExitCode=(\S+)", line).group(1)))
    return out


def check_completed(what, array, merge):
    recs = job_records(array)
    tasks = sorted(t for t, _, _ in recs)
    check(tasks == ["1", "2", "3", "4"], f"{what}: array tasks {tasks}, want 1..4")
    bad = [r for r in recs + job_records(merge) if r[1] != "COMPLETED" or r[2] != "0:0"]
    check(not bad, f"{what}: records not COMPLETED with exit 0:0: {bad}")


def local_reference(d):
    if not os.path.isdir(os.path.join(d, "ref")):
        write(os.path.join(d, "s.toml"), SWEEP)
        r = sh([CLI, "sweep", "s.toml", "--out", "ref", "-q"], cwd=d)
        check(r.returncode == 0, f"local run failed: {r.stderr}")
    return os.path.join(d, "ref")


def test_array_merge():
    d = os.path.join(WORK, "jobs")
    os.makedirs(d, exist_ok=True)
    ref = local_reference(d)
    t0 = time.monotonic()
    array, merge = submit(d, os.path.join(d, "a"), os.path.join(d, "a-result"))
    if not array:
        return
    check(wait_gone([array, merge]), "array_merge: the jobs did not finish within 600 s")
    check_completed("array_merge", array, merge)
    dd = tree_diff(ref, os.path.join(d, "a-result"))
    check(dd == [], f"array_merge: merged folder differs from the local run in {dd}")
    print(f"array_merge: {TASKS} tasks as a 4-task array + merge in {time.monotonic() - t0:.1f} s: "
          "byte-identical to the local run")


def committed(d, shard):
    p = os.path.join(d, "b", f"shard-{shard}", "points", "s")
    return len([n for n in os.listdir(p) if n.endswith(".json")]) if os.path.isdir(p) else 0


def test_kill_requeue():
    d = os.path.join(WORK, "jobs")
    os.makedirs(d, exist_ok=True)
    ref = local_reference(d)
    array, merge = submit(d, os.path.join(d, "b"), os.path.join(d, "b-result"), ["--throttle", "2"])
    if not array:
        return
    task = f"{array}_1"
    t0 = time.monotonic()
    state = ""
    while time.monotonic() - t0 < 300:
        state = sh(["squeue", "-h", "-j", task, "-o", "%T"]).stdout.strip()
        if state == "RUNNING" and committed(d, 1) >= 2:
            break
        time.sleep(0.05)
    before = committed(d, 1)
    check(state == "RUNNING" and before >= 2, f"kill_requeue: task 1 never ran with 2 tasks committed ({state}, {before})")
    r = sh(["scancel", "--signal=KILL", task])
    check(r.returncode == 0, f"kill_requeue: scancel failed: {r.stderr}")
    t1 = time.monotonic()
    while time.monotonic() - t1 < 60 and sh(["squeue", "-h", "-j", task, "-o", "%T"]).stdout.strip():
        time.sleep(0.1)
    killed = committed(d, 1)
    state = [s for t, s, _ in job_records(array) if t == "1"]
    check(state and state[0] in ("CANCELLED", "FAILED") and killed < TASKS // 4,
          f"kill_requeue: after the kill task 1 is {state} with {killed} of {TASKS // 4} tasks committed")
    r = sh(["scontrol", "requeue", task])
    check(r.returncode == 0, f"kill_requeue: scontrol requeue failed: {r.stderr}")
    # Slurm holds a requeued job back for a while (its BeginTime); start it now.
    sh(["scontrol", "update", f"jobid={task}", "StartTime=now"])
    check(wait_gone([array, merge]), "kill_requeue: the jobs did not finish within 600 s")
    check_completed("kill_requeue", array, merge)
    with open(os.path.join(d, "b", "log", "shard-1.log")) as f:
        log = f.read()
    m = re.search(r"shard 1/4: 20 of 80 tasks committed in \S+ \((\d+) run, (\d+) resumed\)", log)
    check(m and int(m.group(2)) == killed and int(m.group(1)) == TASKS // 4 - killed,
          f"kill_requeue: task 1's log does not show it resuming {killed} tasks: {log!r}")
    dd = tree_diff(ref, os.path.join(d, "b-result"))
    check(dd == [], f"kill_requeue: merged folder differs from the local run in {dd}")
    print(f"kill_requeue: task 1 killed after {killed} of {TASKS // 4} tasks, requeued, resumed them; "
          "merged folder byte-identical to the local run")


TESTS = {"array_merge": test_array_merge, "kill_requeue": test_kill_requeue}


def main():
    global CLI, SRC, WORK, CLUSTER
    if len(sys.argv) < 4:
        print(__doc__)
        return 2
    CLI, SRC, WORK = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3])
    CLUSTER = WORK + "-cluster"  # outside WORK: run_named empties WORK
    script = os.path.join(SRC, "scripts", "slurm-local.sh")
    sh(["bash", script, "stop", CLUSTER])  # a cluster left by a killed run of this test
    r = sh(["bash", script, "start", CLUSTER])
    if r.returncode != 0:
        why = (r.stderr.strip().splitlines() or ["no message"])[-1]
        if os.environ.get("STARSIM_SKIP_SLURM") == "1":
            print(f"slurm: skipped (STARSIM_SKIP_SLURM=1): {why}")
            return 77
        print(f"slurm: cannot start a private Slurm cluster here, so the job-array tests cannot run: {why}")
        return 1
    ENV["SLURM_CONF"] = os.path.join(CLUSTER, "slurm.conf")
    try:
        print(r.stdout.strip())
        return run_named(TESTS, WORK, sys.argv[4:])
    finally:
        sh(["bash", script, "stop", CLUSTER])


if __name__ == "__main__":
    sys.exit(main())
