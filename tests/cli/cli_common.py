"""Helpers shared by the command-line test scripts in tests/cli/."""
import os
import pty
import select
import shutil
import subprocess

failures = []  # what check() found wrong, in order


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL", what)


def write(path, text):
    with open(path, "w") as f:
        f.write(text)


def stderr_on_terminal(args, cwd, timeout=60):
    """Runs `args` with stderr on a pseudo-terminal; returns (exit code, what it printed there)."""
    master, slave = pty.openpty()
    p = subprocess.Popen(args, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    seen = b""
    while True:
        r, _, _ = select.select([master], [], [], timeout)
        if not r:
            break
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    p.wait()
    os.close(master)
    return p.returncode, seen.decode("utf-8", "replace")


def tree_diff(a, b):
    """Relative paths of the files that differ between folders a and b (or exist in one only)."""
    def files(root):
        out = {}
        for r, _, names in os.walk(root):
            for n in names:
                p = os.path.join(r, n)
                with open(p, "rb") as f:
                    out[os.path.relpath(p, root)] = f.read()
        return out
    fa, fb = files(a), files(b)
    return sorted(k for k in set(fa) | set(fb) if fa.get(k) != fb.get(k))


def run_named(tests, work, names):
    """Empties `work`, runs the named tests (all when none are named) in order; returns the exit code."""
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    for n in names or list(tests):
        tests[n]()
    print(f"{len(failures)} failure(s)")
    return 1 if failures else 0
