"""The batch engine: many independent tasks, in this process or on a Dask cluster.

:class:`Engine` runs calls serially (no workers), on a local Dask cluster started here
(``workers=N``: N worker processes, one thread each, every socket bound to 127.0.0.1), or on
a running cluster (``scheduler="tcp://HOST:PORT"``).  Dask distributed is imported only here,
and only when a cluster is asked for (optional extra ``batch``).

:func:`run_batch` runs one registered task (:mod:`depthnav.batch.tasks`) per input:

* **resumable** - an input whose outputs the manifest (:mod:`depthnav.batch.manifest`)
  lists as complete, for the same task, input fingerprint and options, with every output
  present and of the recorded SHA-256, is skipped;
* **fault-isolated** - a task that raises is recorded with its error (one line) and the
  others go on;
* **atomic** - a task writes into its own attempt folder ``<out>/.depthnav-batch-tmp/
  <name>.<pid>.<random>/``; only when it has finished are its files renamed (one
  ``os.replace`` each, same file system) into the output folder and then recorded.  A worker
  killed mid-task leaves only its attempt folder (removed at the end of the batch); Dask's
  scheduler gives the task to another worker (``distributed.scheduler.allowed-failures``
  times, then the input is recorded as failed);
* **one progress bar** (tqdm, inputs done / total with ETA) when stderr is a terminal.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import shutil
import sys
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from depthnav.batch.errors import BatchError, SchedulerError
from depthnav.batch.inputs import BatchItem, input_fingerprint
from depthnav.batch.manifest import Manifest, file_sha256

__all__ = [
    "BatchResult",
    "Engine",
    "ItemOutcome",
    "quiet_dask_logs",
    "TMP_DIR",
    "check_scheduler_address",
    "execute_item",
    "run_batch",
]

log = logging.getLogger(__name__)

TMP_DIR = ".depthnav-batch-tmp"
_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9a-fA-F:]+\]|[A-Za-z0-9.\-]+):(\d{1,5})$")


def check_scheduler_address(address: str) -> str:
    """``address`` when it reads ``tcp://HOST:PORT`` (or ``tls://``); SchedulerError else."""
    m = _ADDRESS.match(address or "")
    if not m or not 0 < int(m.group(3)) < 65536:
        raise SchedulerError(f"--scheduler must look like tcp://HOST:PORT, got {address!r}")
    return address


class Engine:
    """Where the calls run: serially here, a local Dask cluster, or a remote scheduler.

    Parameters
    ----------
    workers : int or None
        Start a local cluster of this many worker processes (one thread each) on 127.0.0.1.
        None or 0 with no ``scheduler``: run serially in this process.
    scheduler : str or None
        Address of a running Dask scheduler (``tcp://HOST:PORT``).
    connect_timeout_s : float
        How long to try to reach ``scheduler``.

    Use as a context manager; :attr:`description` says what was started (with the
    dashboard address when there is one).
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 connect_timeout_s: float = 10.0) -> None:
        if workers is not None and scheduler is not None:
            raise BatchError("give either --workers or --scheduler, not both")
        if workers is not None and not 0 <= workers <= 512:
            raise BatchError(f"--workers must be in 0..512, got {workers}")
        if scheduler is not None:
            check_scheduler_address(scheduler)
        if not connect_timeout_s > 0:
            raise BatchError(f"connect timeout must be > 0 s, got {connect_timeout_s}")
        self.workers = workers or 0
        self.scheduler = scheduler
        self.connect_timeout_s = connect_timeout_s
        self.client: Any = None
        self.cluster: Any = None
        self.dashboard_link: str | None = None
        self.description = "serial (this process)"

    @property
    def distributed(self) -> bool:
        """True when calls go to Dask workers."""
        return self.client is not None

    def __enter__(self) -> Engine:
        if self.scheduler is None and self.workers == 0:
            return self
        try:
            # optional extra 'batch': Dask is imported only when a cluster is asked for
            from dask.distributed import Client, LocalCluster
        except ImportError as err:
            raise BatchError("a Dask cluster needs the 'batch' extra: "
                             "pip install 'depthnav[batch]'") from err
        if self.scheduler is not None:
            try:
                self.client = Client(self.scheduler, timeout=f"{self.connect_timeout_s}s",
                                     set_as_default=False)
            except (OSError, TimeoutError) as err:
                raise SchedulerError(f"cannot reach the Dask scheduler at {self.scheduler}: "
                                     f"{str(err).splitlines()[0] if str(err) else err}"
                                     ) from err
            try:  # a scheduler without workers would leave the tasks waiting forever
                self.client.wait_for_workers(1, timeout=self.connect_timeout_s)
            except (OSError, TimeoutError) as err:
                self.close()
                raise SchedulerError(f"the Dask scheduler at {self.scheduler} has no worker "
                                     f"(waited {self.connect_timeout_s:g} s)") from err
            n = len(self.client.scheduler_info().get("workers", {}))
            self.description = f"Dask scheduler {self.scheduler} ({n} workers)"
        else:
            dashboard = _dashboard_available()
            self.cluster = LocalCluster(
                n_workers=self.workers, threads_per_worker=1, processes=True,
                host="127.0.0.1", scheduler_port=0,
                dashboard_address="127.0.0.1:0" if dashboard else ":0",
                silence_logs=logging.CRITICAL)
            self.client = Client(self.cluster, set_as_default=False)
            self.description = (f"local Dask cluster: {self.workers} worker processes on "
                                f"127.0.0.1 ({self.cluster.scheduler_address})")
        with contextlib.suppress(Exception):
            link = self.client.dashboard_link
            if link and _dashboard_available():
                self.dashboard_link = link
        if self.dashboard_link:
            self.description += f", dashboard {self.dashboard_link}"
        elif self.cluster is not None:
            self.description += ", no dashboard (pip install bokeh for one)"
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the client and the local cluster (if this engine started one)."""
        if self.client is not None:
            with contextlib.suppress(Exception):
                self.client.close(timeout=10)
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close(timeout=10)
        self.client = self.cluster = None

    def worker_pids(self) -> list[int]:
        """Process ids of the workers (empty when serial)."""
        if self.client is None:
            return [os.getpid()]
        info = self.client.run(os.getpid)
        return sorted(int(v) for v in info.values())

    def map_unordered(self, fn: Callable[..., Any], calls: Sequence[tuple[Any, ...]],
                      label: str = "depthnav") -> Iterator[tuple[int, Any, BaseException | None]]:
        """Yield ``(index, result, error)`` for ``fn(*calls[index])`` as calls finish.

        Serially, an exception of ``fn`` propagates; on a cluster it is returned as ``error``
        (a worker that died ``allowed-failures`` times gives ``KilledWorker``).  ``label``
        prefixes the Dask task keys (as the dashboard shows them).
        """
        if self.client is None:
            for i, args in enumerate(calls):
                yield i, fn(*args), None
            return
        from dask.distributed import as_completed

        token = uuid.uuid4().hex[:8]
        futures = [self.client.submit(fn, *args, key=f"{label}-{i}-{token}", pure=False)
                   for i, args in enumerate(calls)]
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut in as_completed(futures, loop=self.client.loop):
                i = index[fut.key]
                if fut.status == "finished":
                    yield i, fut.result(), None
                else:
                    err = fut.exception()
                    yield i, None, err if isinstance(err, BaseException) else RuntimeError(
                        str(err))
                fut.release()
        finally:
            pending = [f for f in futures if f.status == "pending"]
            if pending:
                with contextlib.suppress(Exception):
                    self.client.cancel(pending)


def _dashboard_available() -> bool:
    try:
        import bokeh  # noqa: F401  (Dask's dashboard needs it; optional)
    except ImportError:
        return False
    return True


@dataclass
class ItemOutcome:
    """What happened to one input: ``status`` ok (ran now), skipped (complete already), error."""

    name: str
    input: str
    status: str
    row: dict[str, Any] = field(default_factory=dict)
    outputs: dict[str, str] = field(default_factory=dict)
    error: str = ""
    duration_s: float = 0.0
    worker_pid: int = 0


@dataclass
class BatchResult:
    """Outcomes in input order, and where they ran."""

    task: str
    out_dir: Path
    outcomes: list[ItemOutcome]
    engine: str
    wall_s: float

    def count(self, status: str) -> int:
        """How many inputs have ``status``."""
        return sum(o.status == status for o in self.outcomes)


def _one_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    msg = text[0] if text else ""
    return f"{type(err).__name__}: {msg}" if msg else type(err).__name__


def execute_item(task_name: str, input_path: str, out_dir: str, name: str,
                 options: Any) -> ItemOutcome:
    """Run task ``task_name`` on one input (on a worker); never raises for a task error.

    ``input_path``: the input file or folder; ``name``: its output stem (the outputs'
    file-name prefix); ``options``: the task's options.  The outputs appear in ``out_dir``
    only complete, each by one rename, after the task returned; on error none appear.
    """
    from depthnav.batch.tasks import get_task  # lazy: worker-side, keeps the driver light

    t0 = time.perf_counter()
    out = Path(out_dir)
    pid = os.getpid()
    work = out / TMP_DIR / f"{name}.{pid}.{uuid.uuid4().hex[:8]}"
    outcome = ItemOutcome(name=name, input=input_path, status="error", worker_pid=pid)
    try:
        work.mkdir(parents=True)
        task = get_task(task_name)
        row = task.run(Path(input_path), work, name, options)
        produced = sorted(p for p in work.iterdir() if not p.name.startswith("."))
        if any(not p.is_file() for p in produced):
            raise BatchError(f"task {task_name} left a folder output; outputs must be files")
        digests = {p.name: file_sha256(p) for p in produced}
        for p in produced:
            os.replace(p, out / p.name)
        outcome.status, outcome.row, outcome.outputs = "ok", dict(row), digests
    except Exception as err:  # noqa: BLE001 - fault isolation: record it, go on
        outcome.error = _one_line(err)
    finally:
        shutil.rmtree(work, ignore_errors=True)
        with contextlib.suppress(OSError):  # the last task out removes the shared parent
            work.parent.rmdir()
        outcome.duration_s = time.perf_counter() - t0
    return outcome


def _progress(total: int, initial: int, show: bool, desc: str) -> Any:
    if not show or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="input", desc=desc, file=sys.stderr,
                dynamic_ncols=True, smoothing=0.1)


def run_batch(task_name: str, items: Sequence[BatchItem], out_dir: str | Path, options: Any,
              *, options_key: str, engine: Engine, force: bool = False,
              progress: bool = True,
              on_outcome: Callable[[ItemOutcome], None] | None = None) -> BatchResult:
    """Run ``task_name`` on every item; outputs under ``out_dir``; return the outcomes.

    Parameters
    ----------
    task_name : str
        A key of :data:`depthnav.batch.tasks.TASKS`.
    items : sequence of BatchItem
        Inputs with their output stems (:func:`depthnav.batch.inputs.name_items`).
    out_dir : path
        Output folder (created when its parent exists).
    options : object
        The task's options (picklable; shipped to the workers).
    options_key : str
        A stable text of the options a user gave: a changed key redoes every input.
    engine : Engine
        Serial or Dask (entered).
    force : bool
        Replace outputs that this batch's manifest does not list (files of someone else).
    progress : bool
        Show a progress bar (tqdm, on standard error, only when it is a terminal).
    on_outcome : callable, optional
        Called with each :class:`ItemOutcome` of a run input as it finishes (skipped inputs
        aside).

    Raises
    ------
    BatchError
        Unusable output folder, unknown task.
    """
    from depthnav.batch.tasks import get_task  # lazy: worker-side, keeps the driver light

    task = get_task(task_name)
    out = _prepare_out_dir(Path(out_dir))
    manifest = Manifest(out)
    t0 = time.perf_counter()
    outcomes: list[ItemOutcome | None] = [None] * len(items)
    todo: list[int] = []
    fps: dict[int, str] = {}
    for i, it in enumerate(items):
        path = str(it.path.resolve())
        fp = input_fingerprint(it.path)
        fps[i] = fp
        e = manifest.complete(task_name, it.name, path, fp, options_key)
        if e is not None:
            outcomes[i] = ItemOutcome(name=it.name, input=path, status="skipped",
                                      row=dict(e.get("row", {})), outputs=dict(e["outputs"]))
            continue
        owned = manifest.owned_outputs(task_name, it.name)
        clash = [f for f in task.output_names(it.name, options)
                 if (out / f).exists() and f not in owned]
        if clash and not force:
            outcomes[i] = ItemOutcome(
                name=it.name, input=path, status="error",
                error=f"output {out / clash[0]} exists and is not from this batch; "
                      "use --force to overwrite it")
            continue
        todo.append(i)
    manifest.record_intents(task_name, {items[i].name: task.output_names(items[i].name, options)
                                        for i in todo})
    bar = _progress(len(items), len(items) - len(todo), progress, task_name)
    calls = [(task_name, str(items[i].path.resolve()), str(out), items[i].name, options)
             for i in todo]
    try:
        for j, res, err in engine.map_unordered(execute_item, calls, label=f"depthnav-{task_name}"):
            i = todo[j]
            it = items[i]
            if err is not None:
                res = ItemOutcome(name=it.name, input=str(it.path.resolve()), status="error",
                                  error=_worker_error(err))
            assert isinstance(res, ItemOutcome)
            if res.status == "ok":
                manifest.record(task_name, it.name, res.input, fps[i], options_key,
                                res.outputs, {**res.row, "duration_s": round(res.duration_s, 4)})
            outcomes[i] = res
            if on_outcome is not None:
                on_outcome(res)
            if bar is not None:
                bar.update(1)
    except BaseException:
        # Interrupted (Ctrl-C, a driver error): tasks may still run on the workers and would
        # re-create the attempt folder after the clean-up below; stop them first.
        engine.close()
        raise
    finally:
        if bar is not None:
            bar.close()
        shutil.rmtree(out / TMP_DIR, ignore_errors=True)
    manifest.compact()
    done = [o if o is not None else ItemOutcome(name=items[k].name,
                                                input=str(items[k].path.resolve()),
                                                status="not run")
            for k, o in enumerate(outcomes)]
    return BatchResult(task=task_name, out_dir=out, outcomes=done,
                       engine=engine.description, wall_s=time.perf_counter() - t0)


def _worker_error(err: BaseException) -> str:
    if type(err).__name__ == "KilledWorker":
        return "KilledWorker: the worker running this input died on every attempt"
    return _one_line(err)


def _prepare_out_dir(out: Path) -> Path:
    if out.exists() and not out.is_dir():
        raise BatchError(f"--out-dir {out} exists and is not a folder")
    if not out.exists():
        if not out.parent.is_dir():
            raise BatchError(f"--out-dir {out}: its parent folder does not exist")
        try:
            out.mkdir()
        except OSError as err:
            raise BatchError(f"--out-dir {out} cannot be created: {err.strerror}") from err
    if not os.access(out, os.W_OK | os.X_OK):
        raise BatchError(f"--out-dir {out} is not writable")
    return out


def quiet_dask_logs() -> None:
    """Dask logs its cluster's start and stop at INFO: keep only its errors (no -v)."""
    for name in list(logging.root.manager.loggerDict):
        if name.split(".")[0] in ("distributed", "dask", "bokeh", "tornado"):
            logging.getLogger(name).setLevel(logging.ERROR)
