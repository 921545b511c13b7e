#!/bin/bash
# Stop the daemons tests/cluster/start_slurm.sh started (it lists them in
# /run/saropt-slurm.started), in reverse order; daemons it did not start (a cluster that was
# already running, a site's own munged or MariaDB) are left alone.
# RESET=1 also removes the generated configuration, state and logs.
STARTED=${SAROPT_SLURM_STARTED:-/run/saropt-slurm.started}
if [ ! -s "$STARTED" ]; then
  echo "stop_slurm: start_slurm.sh started nothing here (no $STARTED); leaving running daemons alone"
  exit 0
fi
started() { grep -qx "$1" "$STARTED"; }
for d in slurmd slurmctld slurmdbd; do
  if started "$d" && [ -s "/run/$d.pid" ] && kill "$(cat "/run/$d.pid")" 2>/dev/null; then sleep 1; fi
done
if started mariadbd && [ -S /run/mysqld/mysqld.sock ]; then mariadb-admin shutdown 2>/dev/null; fi
if started munged && [ -s /run/munge/munged.pid ]; then kill "$(cat /run/munge/munged.pid)" 2>/dev/null; fi
rc=0
for n in slurmd slurmctld slurmdbd mariadbd munged; do
  started "$n" || continue
  for i in $(seq 20); do pgrep -x "$n" >/dev/null || break; sleep 0.5; done   # up to 10 s each
  if pgrep -x "$n" >/dev/null; then echo "stop_slurm: still running: $n"; rc=1; fi
done
[ $rc = 0 ] && rm -f "$STARTED"
if [ "${RESET:-0}" = 1 ]; then
  rm -rf /etc/slurm/slurm.conf /etc/slurm/slurmdbd.conf /var/spool/slurmctld /var/spool/slurmd /var/log/slurm/* /var/log/mariadbd.out
fi
exit $rc
