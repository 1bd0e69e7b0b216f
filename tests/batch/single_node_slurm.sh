# A single-node Slurm on localhost for the batch test and benchmark (see
# ../shared/notes/single-node-slurm.md): munged, slurmctld and slurmd, as root, everything in
# a temporary folder, stopped by PID. Source it, then:
#   slurm_up            starts them; sets work (the folder) and SLURM_CONF; on failure sets
#                       slurm_why and returns 1 (stopping what started)
#   slurm_down          stops them (by PID) and removes the folder; call it from an EXIT trap
slurm_down() {
  [ -n "${work:-}" ] || return 0
  local pids=() f p alive
  for f in "$work"/slurmd.pid "$work"/slurmctld.pid "$work"/munge/munged.pid; do
    [ -s "$f" ] && pids+=("$(cat "$f")")
  done
  if [ ${#pids[@]} -gt 0 ]; then
    kill "${pids[@]}" 2>/dev/null || true
    for _ in $(seq 30); do
      alive=0
      for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
      [ $alive = 0 ] && break
      sleep 0.2
    done
    for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  fi
  rm -rf "$work"
  work=""
}

slurm_up() {
  local c
  if [ "$(id -u)" != 0 ]; then slurm_why="needs root to start munged, slurmctld and slurmd"; return 1; fi
  for c in munged mungekey slurmctld slurmd sbatch squeue scancel sinfo snakemake runuser; do
    command -v "$c" >/dev/null 2>&1 ||
      { slurm_why="$c not found (scripts/install-deps installs slurm-wlm, munge, snakemake)"; return 1; }
  done
  id munge >/dev/null 2>&1 || { slurm_why="no user munge (the munge package makes it)"; return 1; }
  work="$(mktemp -d /tmp/facerig-slurm.XXXXXX)"
  chmod 755 "$work"
  # munge: its own key and socket, run as user munge.
  mkdir -p "$work/munge"
  chown munge: "$work/munge"
  chmod 755 "$work/munge"
  runuser -u munge -- mungekey --create --keyfile "$work/munge/munge.key" >/dev/null 2>&1 ||
    { slurm_why="mungekey failed"; slurm_down; return 1; }
  runuser -u munge -- munged --socket="$work/munge/munge.socket" \
    --key-file="$work/munge/munge.key" --pid-file="$work/munge/munged.pid" \
    --log-file="$work/munge/munged.log" --seed-file="$work/munge/munged.seed" ||
    { slurm_why="munged did not start"; slurm_down; return 1; }
  # Slurm: one node (this machine as localhost), ports of its own.
  local port=$((20000 + $$ % 20000))
  local mem=$(( $(free -m | awk '/^Mem:/ {print $7}') * 8 / 10 ))
  mkdir -p "$work/state" "$work/spool"
  export SLURM_CONF="$work/slurm.conf"
  cat >"$SLURM_CONF" <<CONF
ClusterName=facerig
SlurmctldHost=localhost
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=500
MailProg=/bin/true
MinJobAge=600
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$mem State=UNKNOWN
PartitionName=day Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
  slurmctld -f "$SLURM_CONF" ||
    { slurm_why="slurmctld did not start ($(tail -1 "$work/slurmctld.log" 2>/dev/null))"; slurm_down; return 1; }
  slurmd -f "$SLURM_CONF" -N localhost ||
    { slurm_why="slurmd did not start ($(tail -1 "$work/slurmd.log" 2>/dev/null))"; slurm_down; return 1; }
  for _ in $(seq 50); do
    sinfo -h -o %t 2>/dev/null | grep -qx idle && return 0
    sleep 0.2
  done
  slurm_why="the node did not come up ($(tail -1 "$work/slurmctld.log" 2>/dev/null))"
  slurm_down
  return 1
}
