"""The window's background jobs: ``main.py`` run in a child process for the
record key (``--record``) and the export key (``--export``), so the window
keeps playing; one job of each kind at a time.

A job that ends well reports its line (the export's summary from its
standard output, or ``done`` formatted with the output path); one that
fails reports the last line of its standard error without the
``main.py: error:`` prefix.
"""
from __future__ import annotations

import subprocess
from dataclasses import dataclass


@dataclass
class Job:
    process: object
    out: str
    done: str          # the status when it succeeds: may hold "{out}" and "{stdout}"


class Jobs:
    """The running jobs by kind; ``runner`` starts a process (subprocess.Popen; tests give another)."""

    def __init__(self):
        self.runner = subprocess.Popen
        self.running: dict[str, Job] = {}

    def busy(self, kind: str) -> bool:
        job = self.running.get(kind)
        return job is not None and job.process.poll() is None

    def start(self, kind: str, command: list[str], out: str, done: str) -> None:
        """Start ``command`` as the ``kind`` job writing ``out``; OSError when it cannot start."""
        process = self.runner(command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
        self.running[kind] = Job(process, out, done)

    def finished(self) -> list[tuple[bool, str]]:
        """``(ok, line)`` of each job that has ended since the last call."""
        out = []
        for kind, job in list(self.running.items()):
            if job.process.poll() is None:
                continue
            del self.running[kind]
            stdout, stderr = job.process.communicate()
            if job.process.returncode == 0:
                first = (stdout or "").strip().splitlines()
                out.append((True, job.done.format(out=job.out, stdout=first[0] if first else job.out)))
            else:
                errors = (stderr or "").strip().splitlines()
                out.append((False, errors[-1].removeprefix("main.py: error: ") if errors else
                            f"{job.out}: {kind} failed (exit status {job.process.returncode})"))
        return out
