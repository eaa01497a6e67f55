"""``colmas sweep``: run every cell of a study as an independent task on dask.distributed, resumably.

* **Where:** a :class:`distributed.LocalCluster` on this machine by default (one single-threaded
  worker process per core), or an existing cluster at ``scheduler`` (``tcp://HOST:PORT``, else the
  ``DASK_SCHEDULER_ADDRESS`` environment variable); ``workers = 0`` runs serially in this process,
  without dask. Workers must see the study's scenario files at the same paths (shared file system, or
  the classic maps, which ship in the package).
* **Results:** :class:`ResultStore`, a folder with a Parquet dataset (``parquet/part-*.parquet``, one
  part per flush, each written to a temporary name then renamed, so an interrupted study leaves only
  whole parts) and ``results.csv`` rewritten from it after every flush; one row per cell (see
  :func:`colmas_app.experiments.study.row_columns`).
* **Resume:** a rerun skips the cells whose key already has an ``ok`` row; failed cells run again, and
  the store keeps one row per cell (the ``ok`` one if any, else the latest failure).
* **Failures:** :func:`~colmas_app.experiments.study.run_cell` turns any error into a failed row; a
  task lost with its workers (``KilledWorker``) is recorded the same way. A worker that dies is
  replaced by the scheduler re-running its tasks elsewhere, so each cell is written exactly once.
* **Progress:** a tqdm bar on stderr with cells done, failed and the ETA.
"""

from __future__ import annotations

import os
import time
import uuid
from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from colmas_app.errors import ColmasError
from colmas_app.experiments.study import Cell, Study, cell_row, row_columns, run_cell

__all__ = ["ResultStore", "SweepSummary", "run_study", "scheduler_address"]

FLUSH_ROWS = 25
"""Rows kept in memory before a Parquet part is written."""
FLUSH_S = 5.0
"""Longest time a finished row waits before it is written [s]."""


def _schema() -> Any:
    import pyarrow as pa

    return pa.schema([(name, getattr(pa, kind)()) for name, kind in row_columns()])


def _atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


class ResultStore:
    """The results folder of a study: a Parquet dataset and a CSV, one row per cell."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.parts = self.folder / "parquet"
        self.csv = self.folder / "results.csv"
        self._rows: dict[str, dict[str, Any]] = {}
        self._pending: list[dict[str, Any]] = []
        self._last_flush = time.monotonic()
        if self.parts.is_dir():
            for row in self._read_parts():
                self._keep(row)

    def _read_parts(self) -> Iterator[dict[str, Any]]:
        import pyarrow.parquet as pq

        for part in sorted(self.parts.glob("part-*.parquet")):
            yield from pq.read_table(part, schema=_schema()).to_pylist()

    def _keep(self, row: dict[str, Any]) -> None:
        old = self._rows.get(row["cell"])
        if old is None or old["status"] != "ok":
            self._rows[row["cell"]] = row

    def rows(self) -> list[dict[str, Any]]:
        """One row per cell: the ``ok`` row if any, else the latest failure."""
        return list(self._rows.values())

    def done(self) -> set[str]:
        """Keys of the cells with an ``ok`` row."""
        return {k for k, r in self._rows.items() if r["status"] == "ok"}

    def add(self, row: dict[str, Any]) -> None:
        """Record a row; written at the next flush (every :data:`FLUSH_ROWS` rows or :data:`FLUSH_S`)."""
        self._keep(row)
        self._pending.append(row)
        if len(self._pending) >= FLUSH_ROWS or time.monotonic() - self._last_flush >= FLUSH_S:
            self.flush()

    def flush(self) -> None:
        """Write the pending rows as one Parquet part and rewrite the CSV (both atomically)."""
        import pyarrow as pa
        import pyarrow.csv as pcsv
        import pyarrow.parquet as pq

        self._last_flush = time.monotonic()
        if not self._pending:
            return
        self.parts.mkdir(parents=True, exist_ok=True)
        part = self.parts / f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        table = pa.Table.from_pylist(self._pending, schema=_schema())
        _atomic_write(part, lambda p: pq.write_table(table, p))
        self._pending = []
        everything = pa.Table.from_pylist(self.rows(), schema=_schema())
        _atomic_write(self.csv, lambda p: pcsv.write_csv(everything, p))


@dataclass(frozen=True)
class SweepSummary:
    """What one ``run_study`` call did."""

    cells: int
    skipped: int
    """Cells already done before this run."""
    ok: int
    failed: int
    wall_s: float
    results: Path


def scheduler_address(given: str | None) -> str | None:
    """The cluster to use: ``given``, else ``DASK_SCHEDULER_ADDRESS``, else None (a local cluster)."""
    return given or os.environ.get("DASK_SCHEDULER_ADDRESS") or None


def _serial(cells: list[Cell]) -> Iterator[dict[str, Any]]:
    for cell in cells:
        yield run_cell(cell)


def _on_dask(cells: list[Cell], address: str | None, workers: int | None,
             connect_timeout_s: float) -> Iterator[dict[str, Any]]:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if address is None:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
    try:
        client = Client(cluster if cluster is not None else address, timeout=connect_timeout_s)
    except OSError as exc:
        raise ColmasError(f"cannot reach the dask scheduler at {address}: {exc}. Start one (`dask scheduler`, then "
                          "`dask worker ADDRESS` on each machine) or fix --scheduler / DASK_SCHEDULER_ADDRESS") from None
    try:
        tag = uuid.uuid4().hex[:8]
        futures = {client.submit(run_cell, cell, key=f"colmas-cell-{cell.key}-{tag}", pure=False): cell
                   for cell in cells}
        for future in as_completed(futures):
            cell = futures.pop(future)
            try:
                row = future.result()
            except Exception as exc:  # the task itself was lost (every worker that ran it died)
                row = cell_row(cell, error=f"{type(exc).__name__}: {exc}")
            future.release()
            yield row
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_study(study: Study, results: str | Path, *, scheduler: str | None = None, workers: int | None = None,
              progress: bool = False, on_row: Callable[[dict[str, Any]], None] | None = None,
              connect_timeout_s: float = 30.0) -> SweepSummary:
    """Run the cells of ``study`` not yet done in ``results`` (see the module docstring).

    ``workers``: processes of the local cluster (default: every core); 0 runs serially without dask;
    not allowed with ``scheduler``. ``on_row`` sees every row once it is recorded. An unreachable
    scheduler is a :class:`~colmas_app.errors.ColmasError` after ``connect_timeout_s``.
    """
    address = scheduler_address(scheduler)
    if address is not None and workers is not None:
        raise ColmasError("--workers sizes a local cluster; an existing cluster (--scheduler or "
                          "DASK_SCHEDULER_ADDRESS) has its own workers: give one or the other")
    if workers is not None and workers < 0:
        raise ColmasError(f"--workers must be 0 (serial) or more, got {workers}")
    store = ResultStore(results)
    done = store.done()
    todo = [c for c in study.cells if c.key not in done]
    rows: Iterator[dict[str, Any]] = iter(())
    if todo:
        rows = _serial(todo) if workers == 0 else _on_dask(todo, address, workers, connect_timeout_s)
    t0 = time.perf_counter()
    ok = failed = 0
    bar = _bar(len(todo), progress)
    try:
        for row in rows:
            store.add(row)
            ok, failed = ok + (row["status"] == "ok"), failed + (row["status"] != "ok")
            if bar is not None:
                bar.set_postfix(done=ok, failed=failed, refresh=False)
                bar.update(1)
            if on_row is not None:
                on_row(row)
    finally:
        if isinstance(rows, Generator):
            rows.close()  # shuts the cluster down now, also when interrupted
        store.flush()
        if bar is not None:
            bar.close()
    return SweepSummary(len(study.cells), len(study.cells) - len(todo), ok, failed,
                        time.perf_counter() - t0, store.folder)


def _bar(total: int, show: bool) -> Any:
    if not show or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="cell", desc="sweep", dynamic_ncols=True, smoothing=0.1)
