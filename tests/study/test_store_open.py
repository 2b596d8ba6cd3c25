"""Opening one store from several processes at the same moment (parallel simulated sessions)."""

import multiprocessing as mp

from hitl_study.study.store import Store


def _open_and_close(data_dir, barrier, results, times):
    barrier.wait()  # all at once, starting on a file that does not exist yet
    try:
        for _ in range(times):
            # the last connection to close checkpoints and removes the WAL while others open
            with Store(data_dir) as store:
                store.db.execute("SELECT count(*) FROM sessions").fetchone()
        results.put("ok")
    except Exception as exc:  # reported to the test, which names it
        results.put(f"{type(exc).__name__}: {exc}")


def test_processes_opening_one_store_at_once_all_get_it(tmp_path):
    ctx = mp.get_context("fork")
    n = 6
    barrier, results = ctx.Barrier(n), ctx.Queue()
    workers = [ctx.Process(target=_open_and_close, args=(tmp_path, barrier, results, 40))
               for _ in range(n)]
    for w in workers:
        w.start()
    for w in workers:
        w.join(120)
    got = [results.get(timeout=5) for _ in range(n)]
    assert got == ["ok"] * n, got
    with Store(tmp_path) as store:
        assert store.db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
