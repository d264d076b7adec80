#!/usr/bin/env bash
# CI: the micro campaign on a real one-node Slurm (Debian's slurm-wlm and munge), through
# profiles/slurm with docs/workflow.md's command for a cluster without accounting. Checks that every
# SLURM job COMPLETED, that only simulations were SLURM jobs, that they carried the profile's
# time limit and the partition from $SLURM_PARTITION, and that the tables equal a local run's.
# Needs root (or passwordless sudo) and apt-get; without them it fails, it does not skip.
# Everything it starts (munged, slurmctld, slurmd, on a private munge socket, private ports and
# state under one temporary folder) is stopped on exit, and the /etc/slurm/slurm.conf it writes
# is removed; it refuses to run where a slurm.conf not its own is there.
#   .ci/slurm_test.sh            (VENV=path/to/venv to use another virtualenv than .venv)
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$PWD
VENV=${VENV:-$REPO/.venv}
export PATH="$VENV/bin:$PATH"
CONFIG=$REPO/tests/data/micro.yaml   # the micro campaign the workflow tests run: 4 simulations
CAMPAIGN_TIMEOUT=${CAMPAIGN_TIMEOUT:-900}

say() { echo "slurm_test: $*"; }
die() { echo "slurm_test: FAILED: $*" >&2; exit 1; }
now() { date +%s.%N; }
since() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" "$1" "$(now)"; }

[ -x "$VENV/bin/snakemake" ] || die "no snakemake in $VENV (run make test first, or set VENV)"
if [ "$(id -u)" -eq 0 ]; then
    SUDO=()
elif command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
    SUDO=(sudo -n)
else
    die "needs root or passwordless sudo to install slurm-wlm and munge and start their daemons"
fi
command -v apt-get >/dev/null || die "needs apt-get (a Debian-like machine) to install slurm-wlm and munge"

# --- install ------------------------------------------------------------------------------
t0=$(now)
if command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v munged >/dev/null; then
    say "slurm-wlm and munge already installed"
else
    # Keep the packages' own services from starting (we start private daemons below).
    POLICY=/usr/sbin/policy-rc.d
    made_policy=0
    if [ ! -e $POLICY ]; then
        printf '#!/bin/sh\nexit 101\n' | "${SUDO[@]}" tee $POLICY >/dev/null
        "${SUDO[@]}" chmod 755 $POLICY
        made_policy=1
    fi
    ok=1
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq &&
        "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
            slurm-wlm munge >/dev/null || ok=0
    if [ $made_policy -eq 1 ]; then "${SUDO[@]}" rm -f $POLICY; fi
    [ $ok -eq 1 ] || die "apt-get could not install slurm-wlm and munge"
fi
T_INSTALL=$(since "$t0")
say "install: ${T_INSTALL} s ($(slurmctld -V))"

# --- configure and start ------------------------------------------------------------------
WORK=$(mktemp -d /tmp/hopper-slurm-ci.XXXXXX)
chmod 755 "$WORK"
PIDS=()
made_conf=0
cleanup() {
    rc=$?
    set +e
    if [ ${#PIDS[@]} -gt 0 ]; then
        "${SUDO[@]}" scancel --full --quiet --partition ci 2>/dev/null
        for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do  # slurmd, slurmctld, then munged
            "${SUDO[@]}" kill "${PIDS[i]}" 2>/dev/null
        done
        for pid in "${PIDS[@]}"; do
            for _ in $(seq 50); do "${SUDO[@]}" kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            "${SUDO[@]}" kill -9 "$pid" 2>/dev/null
        done
        say "stopped slurmd, slurmctld and munged (pids ${PIDS[*]})"
    fi
    if [ $made_conf -eq 1 ]; then "${SUDO[@]}" rm -f /etc/slurm/slurm.conf; fi
    if [ $rc -ne 0 ]; then
        for log in slurmctld.log slurmd.log munged.log campaign.log; do
            [ -f "$WORK/$log" ] && { echo "--- $log (tail)"; tail -n 40 "$WORK/$log"; }
        done
        say "kept $WORK for inspection"
    else
        "${SUDO[@]}" rm -rf "$WORK"
    fi
    exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

mkdir -p "$WORK"/{munge,state,spool,slurm}
chmod 755 "$WORK/munge"
dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$WORK/munge/munge.key"
SOCKET=$WORK/munge/munge.socket
HOST=$(hostname -s)
NODE_LINE=$(slurmd -C | head -n 1)   # this host: NodeName, CPUs, sockets, cores, RealMemory
case "$NODE_LINE" in NodeName=*RealMemory=*) ;; *) die "slurmd -C gave '$NODE_LINE'" ;; esac
# At the default path: the jobs' nested srun (snakemake-executor-plugin-slurm-jobstep) drops
# SLURM_* variables from its environment, SLURM_CONF included, so a private path is not found.
CONF=/etc/slurm/slurm.conf
MARK="# written by hopper_sim .ci/slurm_test.sh"
if [ -e $CONF ] && ! grep -qx "$MARK" $CONF; then
    die "$CONF exists and is not this test's: not overwriting a real cluster's configuration"
fi
"${SUDO[@]}" mkdir -p /etc/slurm
made_conf=1
cat >"$WORK/slurm/slurm.conf" <<EOF
$MARK
ClusterName=hopperci
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCKET
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MinJobAge=300
$NODE_LINE NodeAddr=127.0.0.1 State=UNKNOWN
# Not the default partition: the jobs only find it through \$SLURM_PARTITION and the profile.
PartitionName=ci Nodes=$HOST Default=NO MaxTime=INFINITE State=UP
EOF
"${SUDO[@]}" cp "$WORK/slurm/slurm.conf" $CONF

t0=$(now)
"${SUDO[@]}" munged -F --key-file="$WORK/munge/munge.key" --socket="$SOCKET" \
    --pid-file="$WORK/munge/munged.pid" --seed-file="$WORK/munge/munged.seed" \
    --log-file="$WORK/munged.log" >"$WORK/munged.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do [ -S "$SOCKET" ] && break; sleep 0.1; done
munge -S "$SOCKET" -n | unmunge -S "$SOCKET" >/dev/null || die "munged does not answer on $SOCKET"
"${SUDO[@]}" slurmctld -D -f $CONF -L "$WORK/slurmctld.log" >"$WORK/slurmctld.out" 2>&1 &
PIDS+=($!)
"${SUDO[@]}" slurmd -D -f $CONF -L "$WORK/slurmd.log" >"$WORK/slurmd.out" 2>&1 &
PIDS+=($!)
state=""
for _ in $(seq 300); do  # at most 30 s
    state=$(sinfo -h -N -p ci -o %T 2>/dev/null || true)
    [ "$state" = idle ] && break
    sleep 0.1
done
[ "$state" = idle ] || die "the node is '$state', not idle, 30 s after starting the daemons"
T_DAEMONS=$(since "$t0")
say "daemons: ${T_DAEMONS} s to an idle node: $(sinfo -h -N -o '%N %c CPUs %m MB %T')"

# --- the campaign on SLURM, then locally --------------------------------------------------
export SLURM_PARTITION=ci
unset SLURM_ACCOUNT  # no accounting: the plugin cannot check an account
t0=$(now)
(cd "$WORK" && timeout -s INT -k 60 "$CAMPAIGN_TIMEOUT" \
    "$VENV/bin/snakemake" -s "$REPO/Snakefile" --directory "$WORK/slurm_run" \
    --profile "$REPO/profiles/slurm" --slurm-status-command squeue --configfile "$CONFIG" \
    >"$WORK/campaign.log" 2>&1) || die "the SLURM campaign failed or ran past ${CAMPAIGN_TIMEOUT} s"
T_CAMPAIGN=$(since "$t0")
say "SLURM campaign: ${T_CAMPAIGN} s"

# Accounting is off: the jobs are the controller's, kept MinJobAge (300 s) after they end.
squeue -h --states=all -o '%i|%j|%T|%P|%l|%m' >"$WORK/jobs.txt"
submitted=$(grep -c "has been submitted with SLURM jobid" "$WORK/campaign.log" || true)
simulations=$(grep -c "^rule simulate:" "$WORK/campaign.log" || true)
local_jobs=$(grep -c "^localrule " "$WORK/campaign.log" || true)
n_jobs=$(wc -l <"$WORK/jobs.txt")
say "SLURM jobs: $n_jobs (submitted $submitted, simulate jobs $simulations; $local_jobs local jobs):"
sed 's/^/    /' "$WORK/jobs.txt"
[ "$n_jobs" -gt 0 ] || die "no SLURM jobs seen"
[ "$n_jobs" -eq "$submitted" ] || die "squeue shows $n_jobs jobs, snakemake submitted $submitted"
[ "$n_jobs" -eq "$simulations" ] || die "$n_jobs SLURM jobs for $simulations simulations: not only simulations went to SLURM"
awk -F'|' '$3 != "COMPLETED" {bad=1; print "    not COMPLETED: " $0} END {exit bad}' "$WORK/jobs.txt" \
    || die "a SLURM job did not complete"
awk -F'|' '$4 != "ci" || $5 == "UNLIMITED" || $5 == "" {bad=1; print "    " $0} END {exit bad}' "$WORK/jobs.txt" \
    || die "a job without the partition from \$SLURM_PARTITION or without a time limit"
grep -q "Falling back to 'sacct'" "$WORK/campaign.log" && die "the plugin fell back to sacct"

t0=$(now)
(cd "$WORK" && timeout -s INT -k 60 "$CAMPAIGN_TIMEOUT" \
    "$VENV/bin/snakemake" -s "$REPO/Snakefile" --directory "$WORK/local_run" -j2 --configfile "$CONFIG" \
    >"$WORK/local.log" 2>&1) || { tail -n 40 "$WORK/local.log"; die "the local campaign failed"; }
T_LOCAL=$(since "$t0")
say "local campaign (-j2): ${T_LOCAL} s"

# The tables must be equal, but for the columns that time the run; run files as readable as
# the umask allows (not 0600).
python - "$WORK/slurm_run" "$WORK/local_run" "$(umask)" <<'EOF'
import sys
from pathlib import Path

import pandas as pd

slurm, local, umask = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3], 8)
TIMING = {"wall_time", "particle_steps_per_second"}
a = sorted(p.relative_to(slurm) for p in slurm.glob("results/*/tables/*.csv"))
b = sorted(p.relative_to(local) for p in local.glob("results/*/tables/*.csv"))
assert a and a == b, (a, b)
for rel in a:
    x, y = pd.read_csv(slurm / rel), pd.read_csv(local / rel)
    assert list(x.columns) == list(y.columns), rel
    keep = [c for c in x.columns if c not in TIMING]
    pd.testing.assert_frame_equal(x[keep], y[keep], check_exact=True, obj=str(rel))
runs = sorted(slurm.glob("results/*/runs/**/*.nc"))
assert runs
for p in runs:
    mode = p.stat().st_mode & 0o777
    assert mode == 0o666 & ~umask, f"{p}: mode {mode:o}, umask {umask:o}"
print(f"slurm_test: {len(a)} tables equal to the local run's ({', '.join(str(r.name) for r in a)}); "
      f"{len(runs)} run files mode {0o666 & ~umask:o}")
EOF

say "PASSED: install ${T_INSTALL} s, daemons ${T_DAEMONS} s, SLURM campaign ${T_CAMPAIGN} s" \
    "($n_jobs SLURM jobs, all COMPLETED; $local_jobs local jobs), local campaign ${T_LOCAL} s"
