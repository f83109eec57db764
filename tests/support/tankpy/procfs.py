"""A process's resources, from /proc; None once it is gone."""
import os

SCHED_FIFO = 1


def rss_kib(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except FileNotFoundError:
        pass
    return None


def _stat_fields(path):
    """The fields of a stat file after the command name (which may hold blanks): fields[0] is field 3, state."""
    with open(path) as f:
        return f.read().rsplit(")", 1)[1].split()


def cpu_seconds(pid):
    """utime + stime of a process (all its threads), in seconds."""
    try:
        fields = _stat_fields(f"/proc/{pid}/stat")
    except FileNotFoundError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rt_thread_faults(pid):
    """(minor, major) page faults of the process's SCHED_FIFO thread (tankd's RT loop), or None."""
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except FileNotFoundError:
        return None
    for tid in tids:
        try:
            fields = _stat_fields(f"/proc/{pid}/task/{tid}/stat")
        except FileNotFoundError:
            continue
        if int(fields[38]) == SCHED_FIFO:
            return int(fields[7]), int(fields[9])
    return None
