#!/bin/bash
# Stop what tests/cluster/start_slurm.sh started, by PID file, in reverse order.
# RESET=1 also removes the generated configuration, state and logs.
for f in /run/slurmd.pid /run/slurmctld.pid /run/slurmdbd.pid; do
  if [ -s "$f" ] && kill "$(cat "$f")" 2>/dev/null; then sleep 1; fi
done
if [ -S /run/mysqld/mysqld.sock ]; then mariadb-admin shutdown 2>/dev/null; fi
if [ -s /run/munge/munged.pid ]; then kill "$(cat /run/munge/munged.pid)" 2>/dev/null; fi
rc=0
for n in slurmd slurmctld slurmdbd mariadbd munged; do
  for i in $(seq 20); do pgrep -x "$n" >/dev/null || break; sleep 0.5; done   # up to 10 s each
  if pgrep -x "$n" >/dev/null; then echo "stop_slurm: still running: $n"; rc=1; fi
done
if [ "${RESET:-0}" = 1 ]; then
  rm -rf /etc/slurm/slurm.conf /etc/slurm/slurmdbd.conf /var/spool/slurmctld /var/spool/slurmd /var/log/slurm/* /var/log/mariadbd.out
fi
exit $rc
