"""A campaign's trials on a Dask distributed cluster: connected within a
bounded time, its failures (a scheduler gone, no worker left) said in one
line, never waited on for ever.
"""

from __future__ import annotations

import logging
import time

from activeeye_drake.campaigns.grid import TrialTask
from activeeye_drake.campaigns.worker import crashed_record, run_task
from activeeye_drake.scenario import ScenarioError
from activeeye_drake.scenario.errors import first_line

# How long a campaign waits for a Dask scheduler to answer, s.
SCHEDULER_TIMEOUT_S = 5


def quiet_logger(name: str):
    """Silences a library's loggers (``name`` and those under it, which
    Dask gives levels of their own) but for critical messages; returns what
    puts them back."""
    names = [name] + [n for n in logging.root.manager.loggerDict if n.startswith(name + ".")]
    levels = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL)

    def restore() -> None:
        for n, level in levels.items():
            logging.getLogger(n).setLevel(level)
    return restore


def connect(scheduler):
    """A Dask Client of ``scheduler`` (an address, or a cluster object), or
    ScenarioError naming it when it does not answer in SCHEDULER_TIMEOUT_S."""
    try:
        from distributed import Client
    except ImportError:
        raise ScenarioError("--scheduler needs Dask: pip install 'activeeye_drake[cluster]'") \
            from None
    try:
        return Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as e:
        raise ScenarioError(f"--scheduler {scheduler}: no Dask scheduler answered in "
                            f"{SCHEDULER_TIMEOUT_S} s ({first_line(e)})") from None


def run_on_cluster(scenario_yaml: str, tasks: list[TrialTask], client,
                   plugins: tuple[str, ...] = ()):
    """The same trials on a Dask distributed cluster (the plugins' files at
    the same paths on its workers). A trial whose workers kept dying under
    it (Dask's KilledWorker) is a crashed trial; a cluster that stops
    answering, or that has had no worker for CLUSTER_PATIENCE_S while
    trials wait, is a ClusterFailed (one line), the finished trials kept."""
    import distributed
    futures = {client.submit(run_task, scenario_yaml, task, plugins, pure=False): task
               for task in tasks}
    pending = set(futures)
    since_healthy = time.monotonic()
    done_count = 0
    try:
        while pending:
            try:
                finished, pending = distributed.wait(pending, timeout=CLUSTER_POLL_S,
                                                     return_when="FIRST_COMPLETED")
            except TimeoutError:
                finished = set()
            except Exception as e:
                raise ClusterFailed(client, done_count, len(tasks), _first_words(e)) from None
            for future in finished:
                task = futures[future]
                try:
                    record = future.result()
                except distributed.KilledWorker as e:
                    record = crashed_record(task, f"every Dask worker that ran it died ({e})")
                except Exception as e:
                    raise ClusterFailed(client, done_count, len(tasks), _first_words(e)) \
                        from None
                done_count += 1
                yield record
            problem = _cluster_problem(client)
            if problem is None or finished:
                since_healthy = time.monotonic()
            elif time.monotonic() - since_healthy > CLUSTER_PATIENCE_S:
                raise ClusterFailed(client, done_count, len(tasks),
                                    f"{problem} for {CLUSTER_PATIENCE_S:g} s")
    finally:
        try:
            client.cancel(list(futures))
        except Exception:
            pass            # a cluster that is gone has nothing left to cancel


# How often a Dask campaign looks at its cluster, and how long it waits for
# one with no worker (or no scheduler) before it gives up, s.
CLUSTER_POLL_S = 1.0
CLUSTER_PATIENCE_S = 60.0


class ClusterFailed(Exception):
    """A Dask campaign's cluster stopped running its trials: ``done`` of
    ``total`` were finished (and are in the results file)."""

    def __init__(self, client, done: int, total: int, why: str):
        where = getattr(client, "scheduler", None)
        address = getattr(where, "address", None) or "the Dask scheduler"
        super().__init__(f"the Dask cluster at {address} stopped running trials ({why}) after "
                         f"{done} of this run's {total}; those are kept, and the same command "
                         "resumes")
        self.done, self.total = done, total


def _cluster_problem(client) -> str | None:
    """What keeps a cluster from running trials (None: nothing seen)."""
    if client.status != "running":
        return f"the client is {client.status}, not connected to its scheduler"
    try:
        workers = client.scheduler_info(n_workers=-1).get("workers", {})
    except Exception as e:
        return f"its scheduler does not answer ({_first_words(e)})"
    return None if workers else "no worker"


def _first_words(error: BaseException) -> str:
    name = type(error).__name__
    return f"{name}: {first_line(error, 200)}" if str(error).strip() else name
