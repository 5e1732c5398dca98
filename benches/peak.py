"""Peak resident memory of a child process, for the benchmark scripts ("peak memory
per particle and per element reported by the benchmark").

`run(cmd, **popen_args)` runs `cmd` to completion like `subprocess.run(..., check=True)` and
returns its peak resident set in bytes: Linux's `wait4` reports the largest resident set of the
process and of the children it waited for (`ru_maxrss`, KiB), so for `mpirun` it is the largest
rank's, not their sum. Per-particle and per-element figures come from the difference of two
sizes (`per_item`), so the fixed costs (the binary, the runtime, the thread pool) cancel.
"""

import os
import subprocess


def run(cmd, **popen_args):
    proc = subprocess.Popen(cmd, **popen_args)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, cmd)
    return usage.ru_maxrss * 1024


def per_item(small, large):
    """Bytes per item between two runs `(items, peak bytes)`."""
    (n0, b0), (n1, b1) = small, large
    return (b1 - b0) / (n1 - n0)
