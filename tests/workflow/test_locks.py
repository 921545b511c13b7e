"""Two invocations in one folder (issue 16 item 5): a second one that ends must not remove a
running one's lock, and the running one's command started again is refused."""

import subprocess
import sys
import time

import pytest

SNAKEFILE = '''
from saropt.workflow_locks import keep_other_runs_locks

keep_other_runs_locks()


rule slow:
    output: "slow.txt"
    shell: "for i in $(seq 600); do [ -f release ] && break; sleep 0.2; done; touch {output}"


rule quick:
    output: "quick.txt"
    shell: "touch {output}"
'''


def _snakemake(tmp_path, *args, background=False):
    cmd = [sys.executable, "-m", "snakemake", "--cores", "1", *args]
    if background:
        return subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    return subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)


@pytest.mark.workflow
def test_a_second_invocation_keeps_the_first_ones_lock(tmp_path):
    (tmp_path / "Snakefile").write_text(SNAKEFILE)
    locks = tmp_path / ".snakemake" / "locks"
    first = _snakemake(tmp_path, "slow.txt", background=True)
    try:
        for _ in range(300):  # the first run holds its lock once its DAG is built
            if locks.is_dir() and any(locks.glob("*.output.lock")):
                break
            time.sleep(0.2)
        assert any(locks.glob("*.output.lock")), "the first run never locked"
        other = _snakemake(tmp_path, "quick.txt")
        assert other.returncode == 0, other.stdout + other.stderr
        assert any(locks.glob("*.output.lock")), "the second invocation removed the first one's lock"
        again = _snakemake(tmp_path, "slow.txt")
        assert again.returncode != 0
        assert "cannot be locked" in (again.stdout + again.stderr)
    finally:
        (tmp_path / "release").touch()  # the first run's job may finish now
        out, _ = first.communicate(timeout=120)
    assert first.returncode == 0, out.decode()
    assert (tmp_path / "slow.txt").exists() and not any(locks.glob("*.lock"))
