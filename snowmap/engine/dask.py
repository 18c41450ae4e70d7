"""The dask engine: the block engine's windows computed by dask.distributed workers.

Each window is one task, ``job.compute(reader.read(window))``: the same
:class:`~snowmap.engine.job.Job`, the same :class:`~snowmap.io.read.SceneReader` reads and
the same numba kernels as the block engine, so the pixels are bit-identical. The windows
are the scenario's blocks, at offsets that are multiples of ``block_size``: with a block
size that is a multiple of 512 (the default 1024), every task covers whole output tiles.

Workers read the inputs themselves (every task thread opens its own reader: GDAL handles
cannot be pickled) and send the result blocks back; this process writes them through the
one :class:`~snowmap.io.write.OutputSet` of the run. Workers therefore never write a
GeoTIFF, and the files are committed as valid COGs, all or nothing, exactly as with the
block engine (``docs/cluster.md`` says why, and what a cluster must share). At most
``IN_FLIGHT_PER_THREAD`` windows per worker thread are submitted or waiting to be written,
so memory stays flat whatever the size of the raster. Each task runs the numba kernels on
one thread: the parallelism is dask's, one task per worker thread.

``scheduler`` (``--scheduler``) chooses where the tasks run:

``None``
    a :class:`distributed.LocalCluster` of one single-threaded worker process per core;
``"threads"``
    a cluster of worker threads inside this process (no pickling; tests and debugging);
an address, e.g. ``"tcp://10.0.0.5:8786"``
    an existing dask.distributed scheduler; ``tls://`` with the scenario's ``tls_ca_file``,
    ``tls_cert`` and ``tls_key`` (encryption and mutual authentication).

A scheduler runs the code it is sent and unpickles what it receives, so connecting to
one is trusting it, and anyone who reaches it. The local cluster therefore listens on
127.0.0.1 only (scheduler and dashboard), and its workers keep their scratch files in a
folder private to the run (mode 700), removed when the run ends.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import math
import os
import shutil
import tempfile
import threading
import time
import urllib.parse
import uuid

import numba

from snowmap.engine.job import Job
from snowmap.engine.memory import reuse_freed_memory
from snowmap.errors import UserError
from snowmap.io.read import open_scene
from snowmap.scenario import Scenario, ScenarioError, scheduler_problem

THREADS = "threads"
# Windows submitted per worker thread before the oldest is written: 2 keeps every thread
# busy while the client writes, and bounds memory to about 2 result blocks per thread.
IN_FLIGHT_PER_THREAD = 2
CONNECT_TIMEOUT = "30s"  # to an existing scheduler
# How long a run waits for the first worker of an existing scheduler: batch systems start
# workers after the scheduler (dask-jobqueue's scale(), a SLURM job's srun).
WORKER_TIMEOUT_S = 600.0
# Seconds between looks at the scheduler's worker count: workers that join later get work.
WORKER_POLL_S = 1.0

log = logging.getLogger("snowmap")

# Readers open on this worker process, by (run, thread): each task thread reads through its
# own GDAL handles, and a run's readers are closed when it ends (close_readers).
_readers: dict[tuple[str, int], object] = {}
_readers_lock = threading.Lock()


def compute_windows(job: Job, scenario: Scenario, scene, windows):
    """Yield ``(window, results)`` for each window, in the order given, computed by dask.

    ``results`` is :meth:`Job.compute`'s dictionary. The workers open their own readers
    of the scenario's inputs (``scene``, this process's reader, is not used). A task's
    exception (for instance an input file missing on a worker) is raised here.
    """
    client, cluster = _connect(scenario.scheduler, scenario.tls_files)
    run = uuid.uuid4().hex
    pending = collections.deque()
    try:
        _wait_for_workers(client, scenario.scheduler)
        job_future = client.scatter(job, broadcast=True)
        scenario_future = client.scatter(scenario, broadcast=True)
        queue = iter(windows)
        polled = -math.inf  # so the first pass counts the workers

        def submit_up_to(limit):
            while len(pending) < limit:
                window = next(queue, None)
                if window is None:
                    return
                # pure=False: nothing is cached by key; each window is computed once.
                pending.append((window, client.submit(compute_window, job_future,
                                                      scenario_future, window, run, pure=False)))

        while True:
            if time.monotonic() - polled > WORKER_POLL_S:
                in_flight = IN_FLIGHT_PER_THREAD * max(1, sum(client.nthreads().values()))
                polled = time.monotonic()
            submit_up_to(in_flight)
            if not pending:
                break
            window, future = pending.popleft()
            results = future.result()
            future.release()
            submit_up_to(in_flight)  # before the caller writes: the workers stay busy
            yield window, results
    finally:
        client.cancel([future for _, future in pending])
        with contextlib.suppress(Exception):  # a lost worker has nothing left to close
            client.run(close_readers, run)
        client.close()
        if cluster is not None:
            cluster.close()


def _wait_for_workers(client, scheduler) -> None:
    """Return once the scheduler has a worker; an error after ``WORKER_TIMEOUT_S`` without."""
    if client.nthreads():
        return
    log.info("dask: waiting up to %g s for the first worker of %s", WORKER_TIMEOUT_S, scheduler)
    try:
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT_S)
    except TimeoutError:
        raise UserError(f"dask scheduler {scheduler}: no worker joined within "
                        f"{WORKER_TIMEOUT_S:g} s") from None


def compute_window(job: Job, scenario: Scenario, window, run: str) -> dict:
    """The task run on a worker: read one window of the scenario's inputs and compute it.

    The numba kernels run on one thread: dask already runs one task per worker thread.
    """
    numba.set_num_threads(1)
    if scenario.scheduler is None:  # a worker of this run's own LocalCluster, not a shared one
        reuse_freed_memory()
    return job.compute(_reader(scenario, run).read(window))


def _reader(scenario: Scenario, run: str):
    key = (run, threading.get_ident())
    with _readers_lock:
        reader = _readers.get(key)
    if reader is None:
        reader = open_scene(scenario.inputs)
        with _readers_lock:
            _readers[key] = reader
    return reader


def close_readers(run: str) -> None:
    """Close the readers the tasks of ``run`` opened in this process (run on every worker)."""
    with _readers_lock:
        readers = [_readers.pop(key) for key in [k for k in _readers if k[0] == run]]
    for reader in readers:
        reader.close()


def _connect(scheduler: str | None, tls_files=None):
    """A client to ``scheduler`` and the cluster started for it (None when it existed).

    ``tls_files``: (CA, certificate, key) PEM files of a ``tls://`` scheduler.
    """
    from distributed import Client, LocalCluster
    from distributed.security import Security

    cores = os.cpu_count() or 1
    if scheduler is None or scheduler == THREADS:
        processes = scheduler is None
        # Worker processes talk TCP on loopback only; worker threads in this process inproc.
        network = {"host": "127.0.0.1"} if processes else {}
        scratch = tempfile.mkdtemp(prefix="snowmap-dask-")  # mode 700: this run's only
        try:
            cluster = LocalCluster(n_workers=cores if processes else 1,
                                   threads_per_worker=1 if processes else cores,
                                   processes=processes, **network,
                                   dashboard_address="127.0.0.1:0",  # any free port, loopback
                                   local_directory=scratch, silence_logs=logging.ERROR)
        except BaseException:
            shutil.rmtree(scratch, ignore_errors=True)
            raise
        port = urllib.parse.urlsplit(cluster.dashboard_link).port  # its host may be the LAN's
        log.info("dask: local cluster of %d %s, dashboard http://127.0.0.1:%s/status", cores,
                 "processes" if processes else "threads", port)
        return Client(cluster), _PrivateCluster(cluster, scratch)
    if problem := scheduler_problem(scheduler, *(tls_files or ())):
        raise ScenarioError(problem)
    options = {}
    if tls_files is not None:
        ca, cert, key = (os.fspath(f) for f in tls_files)
        options["security"] = Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key,
                                       require_encryption=True)
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT, **options)
    except (OSError, TimeoutError, ValueError) as exc:
        raise UserError(f"dask scheduler {scheduler}: cannot connect ({exc})") from None
    log.info("dask: scheduler %s", scheduler)
    return client, None


class _PrivateCluster:
    """A local cluster and its scratch folder; :meth:`close` removes both."""

    def __init__(self, cluster, scratch: str):
        self.cluster = cluster
        self.scratch = scratch

    def close(self):
        try:
            self.cluster.close()
        finally:
            shutil.rmtree(self.scratch, ignore_errors=True)
