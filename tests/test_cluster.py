"""A campaign on a Dask cluster started as a user starts one: `dask scheduler` and two
`dask worker` processes on loopback. One worker is killed mid-campaign; the campaign ends
with the results of the same campaign on one machine, and a campaign stopped mid-way
resumes without redoing its finished fits."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from clirun import cli

from salamuscle.fitting.campaign import load_campaign, run_campaign
from salamuscle.fitting.store import RunStore

CAMPAIGN = """
[defaults]
population = 32
iterations = 6
duration = 2.0
transient = 1.0

[[runs]]
name = "a"
seed = 1

[[runs]]
name = "b"
seed = 2
space = "profile"
"""


def _dask(*args: str, log: Path) -> subprocess.Popen:
    # Its own process group, so that killing it takes its children (a nanny's worker) too.
    return subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_" + args[0], *args[1:]],
        stdout=log.open("w"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
        env=os.environ | {"DASK_DISTRIBUTED__WORKER__DAEMON": "False"},
    )


def _wait_for(path: Path, timeout: float = 60.0) -> None:
    start = time.monotonic()
    while not path.exists() or not path.read_text().strip():
        if time.monotonic() - start > timeout:
            raise TimeoutError(f"{path} did not appear in {timeout:g} s")
        time.sleep(0.2)


def _workers(address: str) -> int:
    from dask.distributed import Client

    with Client(address, timeout="10s") as client:
        return len(client.scheduler_info()["workers"])


def _kill(process: subprocess.Popen) -> None:
    os.killpg(process.pid, signal.SIGKILL)
    process.wait(timeout=10)


def _iterations(store_path: Path) -> int:
    """Iterations stored so far: 0 while the campaign has made the file but not yet its
    tables (sqlite creates the file on connecting)."""
    import sqlite3

    with sqlite3.connect(store_path) as db:
        try:
            return db.execute("SELECT COUNT(*) FROM iterations").fetchone()[0]
        except sqlite3.OperationalError:
            return 0


def test_a_campaign_survives_a_killed_worker(tmp_path):
    plan = tmp_path / "campaign.toml"
    plan.write_text(CAMPAIGN)
    with RunStore(tmp_path / "local.sqlite") as store:
        run_campaign(load_campaign(plan), store)
        local = {name: store.run(name) for name in ("a", "b")}

    scheduler_file = tmp_path / "scheduler.json"
    scheduler = _dask(
        "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
        "--scheduler-file", str(scheduler_file), log=tmp_path / "scheduler.log",
    )  # fmt: skip
    workers = []
    try:
        _wait_for(scheduler_file)
        import json

        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for k in range(2):
            workers.append(
                _dask(
                    "worker",
                    address,
                    "--host",
                    "127.0.0.1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--no-nanny",
                    "--name",
                    f"w{k}",
                    log=tmp_path / f"worker{k}.log",
                )
            )
        start = time.monotonic()
        while _workers(address) < 2:
            assert time.monotonic() - start < 60, "the workers did not join"
            time.sleep(0.5)
        store_path = tmp_path / "cluster.sqlite"
        campaign = subprocess.Popen(
            [sys.executable, "-m", "salamuscle", "campaign", str(plan), "--store",
             str(store_path), "--scheduler", address],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        # Kill a worker once the campaign is under way (two iterations stored).
        start = time.monotonic()
        while not store_path.exists() or _iterations(store_path) < 2:
            assert campaign.poll() is None, campaign.communicate()
            assert time.monotonic() - start < 180, "the campaign did not start"
            time.sleep(0.1)
        _kill(workers[0])
        killed_at = _iterations(store_path)
        _out, err = campaign.communicate(timeout=300)
        assert campaign.returncode == 0, err
        assert killed_at < 12 and _workers(address) == 1  # it went on with one worker
        with RunStore(store_path) as store:
            for name in ("a", "b"):
                record = store.run(name)
                assert record.status == "done"
                assert record.best_fitness == local[name].best_fitness
                assert np.array_equal(record.best_unit, local[name].best_unit)
    finally:
        for process in [*workers, scheduler]:
            if process.poll() is None:
                _kill(process)


def test_a_stopped_campaign_resumes_without_redoing_its_finished_fits(tmp_path):
    """Stopped after run a and three iterations of b (asked to stop, as Ctrl-C does), the
    same command skips a, resumes b, and ends where an uninterrupted campaign ends."""
    stop_after = 8  # a checks 5 times (not after its last iteration), b 3 times
    plan = tmp_path / "campaign.toml"
    plan.write_text(CAMPAIGN)
    with RunStore(tmp_path / "whole.sqlite") as store:
        run_campaign(load_campaign(plan), store)
        whole = {name: store.run(name) for name in ("a", "b")}
    calls = {"n": 0}

    def stop() -> bool:
        calls["n"] += 1
        return calls["n"] >= stop_after

    store_path = tmp_path / "runs.sqlite"
    with RunStore(store_path) as store:
        run_campaign(load_campaign(plan), store, should_stop=stop)
        assert store.run("a").status == "done" and store.run("b").status == "stopped"
        a_iterations = store.history("a").wall_s.size
    again = cli("campaign", plan, "--store", store_path)
    assert again.returncode == 0, again.stderr
    with RunStore(store_path) as store:
        assert store.history("a").wall_s.size == a_iterations  # not redone
        for name in ("a", "b"):
            assert store.run(name).best_fitness == whole[name].best_fitness
            assert np.array_equal(store.run(name).best_unit, whole[name].best_unit)
