#!/bin/bash
# Start a single-node Slurm cluster on localhost (munged + slurmctld + slurmd, no systemd),
# for testing `snakemake --executor slurm` (tests/workflow/test_slurm.py, profiles/slurm).
#
#   tests/cluster/start_slurm.sh            # as root (sudo where there is one): squeue-only cluster
#   WITH_DBD=1 tests/cluster/start_slurm.sh # also MariaDB + slurmdbd, so that sacct works
#
# Idempotent: if the node already answers `sinfo` as idle/mixed/allocated it only says so.
# Installs the Debian packages it needs (apt-get, --no-install-recommends) when they are
# missing; set NO_APT=1 to forbid that. On any failure it prints the step that failed and the
# tail of the relevant log, and exits non-zero (rc 2: cannot run here, e.g. not root).
# Recipe and traps: ../shared/notes/local-slurm.md (munge key owned by munge, MinJobAge >=
# 3 x the first status-check delay for squeue polling, slurmdbd.conf mode 0600).
# Stop with tests/cluster/stop_slurm.sh, which stops only the daemons this script started
# (listed in $STARTED, one per line); daemons that were already running are left alone.
set -euo pipefail
WITH_DBD=${WITH_DBD:-0}
LOG=/var/log/slurm
#: the daemons this script started, for stop_slurm.sh
STARTED=${SAROPT_SLURM_STARTED:-/run/saropt-slurm.started}
STEP="start"
fail() {
  local rc=$?
  echo "start_slurm: FAILED at step '$STEP' (rc $rc)" >&2
  for f in "$LOG/slurmctld.log" "$LOG/slurmd.log" "$LOG/slurmdbd.log" /var/log/mariadbd.out /var/log/munge/munged.log /tmp/start_slurm.apt.log; do
    [ -s "$f" ] && { echo "--- tail $f" >&2; tail -n 15 "$f" >&2; }
  done
  exit "$rc"
}
trap fail ERR

if [ "$(id -u)" != 0 ]; then
  echo "start_slurm: needs root (daemons, /etc/slurm); running as $(id -un)" >&2
  exit 2
fi

if command -v sinfo >/dev/null 2>&1 && timeout 5 sinfo -h -o %t 2>/dev/null | grep -Eq '^(idle|mix|alloc)'; then
  echo "start_slurm: already running"; sinfo; exit 0
fi

STEP="apt-get install"
PKGS="slurmctld slurmd slurm-client munge"
[ "$WITH_DBD" = 1 ] && PKGS="$PKGS slurmdbd mariadb-server"
missing=""
for p in $PKGS; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
if [ -n "$missing" ]; then
  if [ "${NO_APT:-0}" = 1 ] || ! command -v apt-get >/dev/null 2>&1; then
    echo "start_slurm: packages missing:$missing (and NO_APT=1 or no apt-get)" >&2; exit 2
  fi
  echo "start_slurm: installing$missing"
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing) \
    >/tmp/start_slurm.apt.log 2>&1
fi

STEP="host name"
H=$(hostname -s)
getent hosts "$H" >/dev/null || echo "127.0.0.1 $H" >>/etc/hosts
MEM=$(( $(slurmd -C | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p') - 1024 ))   # leave ~1 GiB
CPUS=$(nproc)

STEP="munge"
[ -s /etc/munge/munge.key ] || runuser -u munge -- mungekey --create
chown munge:munge /etc/munge/munge.key && chmod 0600 /etc/munge/munge.key
install -d -o munge -g munge -m 0755 /run/munge
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  runuser -u munge -- /usr/sbin/munged
  echo munged >>"$STARTED"
  for i in $(seq 10); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.5; done
fi
munge -n | unmunge >/dev/null

mkdir -p /var/spool/slurmctld /var/spool/slurmd "$LOG"
if [ "$WITH_DBD" = 1 ]; then
  STEP="mariadb"
  ACCT="AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost"
  install -d -o mysql -g mysql /run/mysqld
  if ! mariadb-admin ping >/dev/null 2>&1; then
    /usr/sbin/mariadbd --user=mysql --bind-address=127.0.0.1 >/var/log/mariadbd.out 2>&1 &
    echo mariadbd >>"$STARTED"
    for i in $(seq 30); do mariadb-admin ping >/dev/null 2>&1 && break; sleep 1; done
  fi
  mariadb -u root <<'SQL'
CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY 'slurmpass';
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost';
FLUSH PRIVILEGES;
SQL
  STEP="slurmdbd"
  cat > /etc/slurm/slurmdbd.conf <<'CONF'
AuthType=auth/munge
DbdHost=localhost
SlurmUser=root
LogFile=/var/log/slurm/slurmdbd.log
PidFile=/run/slurmdbd.pid
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageUser=slurm
StoragePass=slurmpass
StorageLoc=slurm_acct_db
CONF
  chmod 600 /etc/slurm/slurmdbd.conf
  if ! { [ -s /run/slurmdbd.pid ] && kill -0 "$(cat /run/slurmdbd.pid)" 2>/dev/null; }; then
    /usr/sbin/slurmdbd
    echo slurmdbd >>"$STARTED"
    for i in $(seq 30); do grep -q 'slurmdbd version .* started' "$LOG/slurmdbd.log" 2>/dev/null && break; sleep 1; done
  fi
else
  ACCT="AccountingStorageType=accounting_storage/none"
fi

STEP="slurm.conf"
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=localcluster
SlurmctldHost=$H
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
MpiDefault=none
MailProg=/bin/true
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdLogFile=$LOG/slurmd.log
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/linux
$ACCT
JobCompType=jobcomp/filetxt
JobCompLoc=$LOG/jobcomp.log
# finished jobs stay visible to squeue --states=all for 10 min (the plugin's squeue polling needs it)
MinJobAge=600
ReturnToService=2
DefMemPerCPU=500
NodeName=$H CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF

STEP="slurmctld"
for d in slurmctld slurmd; do   # stale daemons from an earlier, broken start
  if [ -s "/run/$d.pid" ] && kill -0 "$(cat /run/$d.pid)" 2>/dev/null; then kill "$(cat /run/$d.pid)"; sleep 1; fi
done
/usr/sbin/slurmctld
echo slurmctld >>"$STARTED"
STEP="slurmd"
/usr/sbin/slurmd
echo slurmd >>"$STARTED"
STEP="node idle"
for i in $(seq 30); do sinfo -h -o %t 2>/dev/null | grep -Eq '^idle' && break; sleep 1; done
sinfo -h -o %t | grep -Eq '^idle'
STEP="smoke test (srun hostname)"
timeout 30 srun -t 1 --mem=100 hostname >/dev/null
echo "start_slurm: up (WITH_DBD=$WITH_DBD)"
sinfo
