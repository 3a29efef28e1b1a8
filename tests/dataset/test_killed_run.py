"""A simulate run killed with SIGKILL: its processes end with it, and the next run clears its temporary files."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path

import pytest

import roadside.dataset.simulate as simulate_module
from roadside.config import load_profile

PARENT = textwrap.dedent("""
    import os
    import sys
    import time

    from roadside.dataset.pool import scenario_pool, tick


    def nap():
        tick(os.getpid())
        time.sleep(300)


    if __name__ == "__main__":
        with scenario_pool(2) as (pool, ticks):
            futures = [pool.submit(nap) for _ in range(2)]
            pids = sorted(ticks.get(timeout=120) for _ in range(2))
            print(" ".join(map(str, pids)), flush=True)
            time.sleep(300)
""")


def _children(pid: int) -> set[int]:
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == pid:
            found.add(int(stat.parent.name))
    return found


def _running(pid: int) -> bool:
    """Whether ``pid`` exists and is not a zombie (a dead process init has not reaped yet)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_and_every_other_child_die_with_a_killed_parent(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(PARENT)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[2]),
                                                        os.environ.get("PYTHONPATH", "")])}
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, env=env)
    children: set[int] = set()
    try:
        workers = {int(p) for p in parent.stdout.readline().split()}
        children = _children(parent.pid)
        assert len(workers) == 2 and workers <= children  # and multiprocessing's resource tracker, if it started one
        assert all(_running(p) for p in children)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_running(p) for p in children):
            time.sleep(0.1)
        assert [p for p in children if _running(p)] == []
    finally:  # a failing run must not leave its processes behind either
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        for pid in children:
            if _running(pid):
                os.kill(pid, signal.SIGKILL)


def test_a_child_whose_parent_is_already_gone_ends_at_once(tmp_path):
    code = "import sys; from roadside.dataset.pool import die_with_parent; die_with_parent(int(sys.argv[1])); " \
           "print('still here')"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[2]),
                                                        os.environ.get("PYTHONPATH", "")])}
    gone = subprocess.run([sys.executable, "-c", code, "1"], capture_output=True, text=True, env=env)
    assert gone.returncode == 1 and "still here" not in gone.stdout
    here = subprocess.run([sys.executable, "-c", code, str(os.getpid())], capture_output=True, text=True, env=env)
    assert here.returncode == 0 and "still here" in here.stdout


class _Stop(Exception):
    pass


def test_a_restarted_run_first_deletes_the_temporary_files_of_the_dead_one(tmp_path, monkeypatch):
    p = load_profile("smoke")
    p = replace(p, dataset=replace(p.dataset, warmup_s=60.0))
    out = tmp_path / "ds"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead_pid = int(dead.stdout)
    seen = {}

    def stop_before_work(*args, **kwargs):  # simulate has claimed the folder: look, then stop
        seen["files"] = sorted(str(f.relative_to(out)) for f in out.rglob("*") if f.is_file())
        raise _Stop

    monkeypatch.setattr(simulate_module, "build_network", stop_before_work)
    with pytest.raises(_Stop):
        simulate_module.simulate(p, out, frames=2, seed=0, progress=False)  # claims the folder
    (out / "training" / "velodyne").mkdir(parents=True)
    stale = [out / "training" / "velodyne" / f".000001.bin.tmp{dead_pid}", out / f".manifest.json.tmp{dead_pid}"]
    live = out / "training" / "velodyne" / f".000002.bin.tmp{os.getppid()}"
    keep = [out / "training" / "velodyne" / "000000.bin", out / "training" / "velodyne" / ".000003.bin.tmpx", live]
    for f in stale + keep:
        f.write_bytes(b"partial")
    with pytest.raises(_Stop):
        simulate_module.simulate(p, out, frames=2, seed=0, progress=False)
    assert not any(str(f.relative_to(out)) in seen["files"] for f in stale)
    assert all(str(f.relative_to(out)) in seen["files"] for f in keep)
    assert all(f.exists() for f in keep) and not any(f.exists() for f in stale)
