"""One writer per campaign directory.

A campaign holds an exclusive ``flock`` on ``DIR/campaign.lock`` while it
runs, and writes into the file who it is (pid, host, start time). The kernel
releases the lock when the process ends, however it ends: a lock file that
still names a writer but whose lock is free was left by a process that is
gone (killed), and the next campaign takes it over and says so. A clean exit
empties the file.

``flock`` is advisory and local: a writer on another host (a directory on
a network file system) may not hold it where this host can see it, so a
lock naming another host is never taken over without the user's word.
"""

from __future__ import annotations

import dataclasses as dc
import datetime
import fcntl
import json
import os
import socket
from pathlib import Path

from activeeye_drake.durable_files import DiskFull, is_no_room
from activeeye_drake.scenario import ScenarioError

LOCK_FILE = "campaign.lock"


@dc.dataclass(frozen=True)
class Writer:
    """Who holds (or held) a campaign directory's lock."""

    pid: int
    host: str
    started: str          # ISO 8601, UTC

    def __str__(self) -> str:
        return f"pid {self.pid} on {self.host}, started {self.started}"

    @staticmethod
    def this_process() -> "Writer":
        return Writer(os.getpid(), socket.gethostname(),
                      datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"))

    @staticmethod
    def parse(text: str) -> "Writer | None":
        try:
            data = json.loads(text)
            return Writer(int(data["pid"]), str(data["host"]), str(data["started"]))
        except (ValueError, KeyError, TypeError):
            return None


class CampaignLock:
    """The lock of one campaign directory, held from :meth:`acquire` to
    :meth:`release` (or the end of the process)."""

    def __init__(self, out_dir: Path):
        self.path = Path(out_dir) / LOCK_FILE
        self._fd: int | None = None
        # The writer whose lock this one took over (its process gone), if any.
        self.took_over: Writer | None = None

    def acquire(self) -> "CampaignLock":
        """Takes the lock, or raises ScenarioError naming the campaign that
        holds it. The directory must exist."""
        if self.path.is_dir():
            raise ScenarioError(f"{self.path} is a directory, not a campaign's lock file: "
                                "move it away to write this campaign")
        who = json.dumps(dc.asdict(Writer.this_process())).encode() + b"\n"
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as e:
            if is_no_room(e):
                raise DiskFull(self.path, len(who)) from None
            raise
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = Writer.parse(_read(fd))
            os.close(fd)
            who = str(holder) if holder is not None else "a process that has not said who"
            raise ScenarioError(
                f"{self.path.parent} is being written by another campaign ({who}); one "
                "campaign writes a directory at a time: wait for it, or stop it") from None
        previous = Writer.parse(_read(fd))
        if previous is not None and previous.host != socket.gethostname():
            os.close(fd)
            raise ScenarioError(
                f"{self.path.parent} is locked by a campaign on another host ({previous}), "
                f"which this host cannot check; if it has stopped, delete {self.path}")
        self.took_over = previous
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, who, 0)
            os.fsync(fd)
        except OSError as e:
            os.close(fd)        # (the lock goes with it)
            if is_no_room(e):
                raise DiskFull(self.path, len(who)) from None
            raise
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        os.ftruncate(self._fd, 0)
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> "CampaignLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def running_writer(out_dir: Path) -> Writer | None:
    """The campaign writing ``out_dir`` now, on this host (its lock held),
    or None: no campaign holds the directory's lock."""
    path = Path(out_dir) / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return Writer.parse(_read(fd)) or Writer(0, "?", "?")
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def _read(fd: int) -> str:
    return os.pread(fd, 4096, 0).decode(errors="replace")
