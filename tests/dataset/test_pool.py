"""roadside.dataset.pool: the workers' progress queue, read or not."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

SCRIPT = textwrap.dedent("""
    import os
    import sys

    from roadside.dataset.pool import scenario_pool, tick


    def report(n):
        for i in range(n):
            tick(i)
        return os.getpid()


    if __name__ == "__main__":
        with scenario_pool(2) as (pool, ticks):  # read: every tick arrives
            futures = [pool.submit(report, 500) for _ in range(2)]
            got = sorted(ticks.get(timeout=60) for _ in range(1000))
            assert got == sorted(list(range(500)) * 2), got[:10]
            assert all(f.result() for f in futures)
        with scenario_pool(2) as (pool, _):  # never read: far more than a pipe holds, and the pool still closes
            assert all(f.result() for f in [pool.submit(report, 50_000) for _ in range(2)])
        tick("outside a pool")  # a no-op here
        print("ok")
""")


def test_ticks_arrive_and_an_unread_queue_does_not_hang_the_pool(tmp_path):
    script = tmp_path / "pool_script.py"
    script.write_text(SCRIPT)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[2]),
                                                        os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=90)
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stderr[-2000:]
