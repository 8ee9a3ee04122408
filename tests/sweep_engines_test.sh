#!/usr/bin/env bash
# shearjam sweep / collect, one engine per invocation:
#   sweep_engines_test.sh APP local     expansion, bad input, resume, no redo, a failing run
#   sweep_engines_test.sh APP parallel  the same tiny sweep through GNU parallel
#   sweep_engines_test.sh APP slurm     the same tiny sweep as a job array on a real single-node
#                                       Slurm started here (munged, slurmctld, slurmd)
# The parallel and slurm modes merge their results and compare them with the local engine's, bit
# for bit. A missing tool is installed with apt-get when we are root; if that is impossible, or
# Slurm does not start, the test exits 77 (ctest: skipped) with the reason.
set -uo pipefail
app=$(realpath "$1")
mode=$2
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d /tmp/shearjam-sweep-test.XXXXXX)
daemons=()
cleanup() {
  if [ -n "${SLURM_CONF:-}" ] && command -v scancel >/dev/null; then
    timeout 10 scancel --quiet --user="$(id -un)" 2>/dev/null || true
  fi
  for pid in "${daemons[@]}"; do kill "$pid" 2>/dev/null; done
  for pid in "${daemons[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null
  done
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }
skip() { echo "SKIPPED: $*"; exit 77; }

tiny_scene='[scene]
particles = 16
phi = 0.8
aspect_ratio = 2
stiffness = 100
shear_rate = 0.05
integrator = euler
preparation_strain = 0.5
strain_before_reversal = 1
strain_after_reversal = 0.6
output_every = 0.05
snapshot_every = 0
figures = false
realizations = 2
seed = 7'
printf '%s\n[sweep]\nphi = 0.78, 0.8\n' "$tiny_scene" > "$work/study.ini"

# The local engine's results: the reference of every engine.
reference() {
  "$app" sweep --config "$work/study.ini" --output "$work/local" --engine local --jobs 2 --quiet \
    || fail "the local sweep failed (exit $?)"
  "$app" collect "$work/local" --quiet > /dev/null || fail "collect of the local sweep failed"
}

# The merged tables, and every run's outputs, equal to the local engine's byte for byte.
same_as_reference() {
  local dir=$1 what=$2
  cmp "$work/local/collected.csv" "$dir/collected.csv" \
    || fail "$what: collected.csv differs from the local engine's"
  cmp "$work/local/manifest.csv" "$dir/manifest.csv" || fail "$what: manifest.csv differs"
  local n=0
  for run in "$work"/local/runs/*; do
    id=$(basename "$run")
    for f in scene.ini summary.csv realization_000/timeseries.csv \
             realization_000/preparation.csv realization_000/summary.json; do
      cmp "$run/$f" "$dir/runs/$id/$f" || fail "$what: runs/$id/$f differs from the local engine's"
    done
    n=$((n + 1))
  done
  [ $n -eq 4 ] || fail "$what: expected 4 runs, found $n"
  [ "$(grep -c ',done,' "$dir/collected.csv")" -eq 4 ] || fail "$what: not every run is done"
}

# apt-get install, serialized between tests, only when we are root; 77 when impossible.
install_packages() {
  [ "$(id -u)" -eq 0 ] || skip "$* missing and not root: cannot apt-get install"
  command -v apt-get >/dev/null || skip "$* missing and no apt-get"
  local t0=$SECONDS
  (
    flock 9
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q --no-install-recommends "$@" > "$work/apt.log" 2>&1 \
      || { apt-get update -q >> "$work/apt.log" 2>&1 &&
           apt-get install -y -q --no-install-recommends "$@" >> "$work/apt.log" 2>&1; }
  ) 9> /tmp/shearjam-test-apt.lock || { tail -5 "$work/apt.log"; skip "apt-get install $* failed"; }
  echo "installed $* in $((SECONDS - t0)) s"
}

case $mode in
local)
  # 1. Bad study files: exit 2, a message naming the key, nothing written.
  expect_rejected() {
    local what=$1 pattern=$2 body=$3
    printf '%s\n' "$body" > "$work/bad.ini"
    "$app" sweep --config "$work/bad.ini" --output "$work/bad" > "$work/bad.out" 2>&1
    local rc=$?
    [ $rc -eq 2 ] || fail "$what: exit code $rc (expected 2): $(cat "$work/bad.out")"
    grep -q -- "$pattern" "$work/bad.out" || fail "$what: message lacks '$pattern': $(cat "$work/bad.out")"
    [ ! -e "$work/bad" ] || fail "$what: $work/bad was written"
  }
  expect_rejected "unknown swept key" "unknown key 'phy'" "$(printf '%s\n[sweep]\nphy = 0.8' "$tiny_scene")"
  expect_rejected "swept value out of range" "key 'phi' = 0.99 is out of range (allowed: (0, 0.95\]" \
    "$(printf '%s\n[sweep]\nphi = 0.8, 0.99' "$tiny_scene")"
  expect_rejected "point the scene validation refuses" "point 1 (phi = 0.93): key 'phi' = 0.93" \
    "$(printf '%s\n[sweep]\nphi = 0.8, 0.93' "$tiny_scene")"
  expect_rejected "realizations swept" "key 'realizations' cannot be swept" \
    "$(printf '%s\n[sweep]\nrealizations = 1, 2' "$tiny_scene")"
  expect_rejected "unknown section" "unknown section '\[study\]'" "$(printf '%s\n[study]\nx = 1' "$tiny_scene")"
  expect_rejected "bad slurm time" "key 'time' = '1h'" "$(printf '%s\n[slurm]\ntime = 1h' "$tiny_scene")"
  expect_rejected "bad base key" "key 'particles': 'many' is not an integer" \
    "$(printf '%s\nparticles = many\n[sweep]\nphi = 0.8' "$tiny_scene")"
  "$app" sweep --config "$work/study.ini" --output "$work/bad" --engine cloud > "$work/bad.out" 2>&1
  [ $? -eq 2 ] && grep -q "allowed: local, parallel, slurm" "$work/bad.out" && [ ! -e "$work/bad" ] \
    || fail "--engine cloud: $(cat "$work/bad.out")"
  "$app" sweep --help | grep -q -- "--engine" || fail "sweep --help"
  "$app" collect --help | grep -q "collected.csv" || fail "collect --help"

  # 2. The expansion: 2 points x 2 realizations, each run a complete scene with its own seed.
  "$app" sweep --config "$work/study.ini" --output "$work/dry" --dry-run > "$work/dry.out" \
    || fail "dry run failed"
  [ "$(wc -l < "$work/dry/manifest.csv")" -eq 5 ] || fail "manifest.csv should have 1 + 4 lines"
  head -1 "$work/dry/manifest.csv" | grep -qx "index,run_id,directory,point,realization,phi,seed" \
    || fail "manifest header: $(head -1 "$work/dry/manifest.csv")"
  [ "$(cut -d, -f7 "$work/dry/manifest.csv" | tail -n +2 | sort -u | wc -l)" -eq 4 ] \
    || fail "the four runs should have four different seeds"
  [ "$(wc -l < "$work/dry.out")" -eq 4 ] || fail "the dry run should list 4 tasks"
  [ ! -e "$work/dry/runs/p000-r00/meta.json" ] || fail "the dry run ran something"
  for s in "$work"/dry/runs/*/scene.ini; do
    grep -qx "realizations = 1" "$s" || fail "$s: realizations is not 1"
    [ "$(grep -c ' = ' "$s")" -eq "$("$app" run --help | grep -c '^  [a-z_]* = ')" ] \
      || fail "$s does not hold every scene key"
  done
  grep -qx "phi = 0.80000000000000004" "$work/dry/runs/p001-r01/scene.ini" || fail "p001 phi"

  # 3. The local engine runs them all; collect merges them.
  reference
  [ "$(wc -l < "$work/local/collected.csv")" -eq 5 ] || fail "collected.csv should have 5 lines"
  head -1 "$work/local/collected.csv" | grep -q "^run_id,point,realization,phi,aspect_ratio,status,run_seed,realization_seed,verdict,arrested," \
    || fail "collected.csv header: $(head -1 "$work/local/collected.csv")"
  # A run of the sweep is the run `shearjam run` makes of its scene.ini, bit for bit.
  "$app" run --config "$work/local/runs/p001-r00/scene.ini" --output "$work/direct" --quiet \
    || fail "shearjam run on a sweep's scene.ini failed"
  for f in scene.ini summary.csv realization_000/timeseries.csv; do
    cmp "$work/direct/$f" "$work/local/runs/p001-r00/$f" || fail "sweep run differs from shearjam run: $f"
  done

  # 4. Rerunning the same study redoes nothing; a different study in DIR is refused.
  before=$(cd "$work/local" && md5sum runs/*/summary.csv runs/*/realization_000/timeseries.csv)
  "$app" sweep --config "$work/study.ini" --output "$work/local" > "$work/again.out" 2>&1 \
    || fail "rerunning a finished sweep: $(cat "$work/again.out")"
  grep -q "4 done" "$work/again.out" || fail "rerun should report 4 done: $(cat "$work/again.out")"
  [ "$(grep -c "starts" "$work"/local/runs/*/task.log | awk -F: '{s += $2} END {print s}')" -eq 4 ] \
    || fail "a finished run was started again"
  [ "$before" = "$(cd "$work/local" && md5sum runs/*/summary.csv runs/*/realization_000/timeseries.csv)" ] \
    || fail "a finished run was rewritten"
  sed 's/^seed = 7$/seed = 8/' "$work/study.ini" > "$work/other.ini"
  "$app" sweep --config "$work/other.ini" --output "$work/local" > "$work/other.out" 2>&1
  [ $? -eq 2 ] && grep -q "different study" "$work/other.out" \
    || fail "a different study in an existing DIR was not refused: $(cat "$work/other.out")"
  [ "$before" = "$(cd "$work/local" && md5sum runs/*/summary.csv runs/*/realization_000/timeseries.csv)" ] \
    || fail "the refused study touched DIR"
  mkdir "$work/notasweep" && touch "$work/notasweep/keep"
  "$app" sweep --config "$work/study.ini" --output "$work/notasweep" --force > /dev/null 2>&1
  [ $? -eq 2 ] && [ -e "$work/notasweep/keep" ] || fail "a non-sweep directory was overwritten"

  # 5. Interrupted (SIGTERM to the sweep, which stops its tasks at a checkpoint) and continued:
  #    the same merged table as the uninterrupted sweep.
  "$app" sweep --config "$work/study.ini" --output "$work/cut" --jobs 2 --quiet &
  pid=$!
  sleep 0.15
  kill -TERM $pid
  wait $pid
  rc=$?
  [ $rc -eq 130 ] || [ $rc -eq 0 ] || fail "interrupted sweep: exit code $rc (expected 130 or 0)"
  "$app" collect "$work/cut" > "$work/cut.out"
  echo "after the interruption: $(tail -1 "$work/cut.out")"
  "$app" sweep --output "$work/cut" --quiet || fail "continuing the interrupted sweep failed"
  "$app" collect "$work/cut" --quiet > /dev/null || fail "collect after continuing"
  cmp "$work/local/collected.csv" "$work/cut/collected.csv" \
    || fail "the interrupted and continued sweep differs from the uninterrupted one"

  # 6. A run that fails at run time (a preparation allowed too little strain to reach phi: the
  #    scene passes every check up front, `shearjam run` rejects it when it runs) is reported with
  #    its reason and does not stop the others.
  printf '%s\n[sweep]\npreparation_max_strain = 0.01, 60\n' "$tiny_scene" > "$work/failing.ini"
  "$app" sweep --config "$work/failing.ini" --output "$work/failing" --jobs 2 --quiet
  rc=$?
  [ $rc -eq 3 ] || fail "a sweep with a failing run should exit 3, not $rc"
  "$app" collect "$work/failing" > "$work/failing.out"
  rc=$?
  [ $rc -eq 3 ] || fail "collect of a sweep with a failing run should exit 3, not $rc"
  grep -q "2 done, 2 failed" "$work/failing.out" || fail "collect totals: $(cat "$work/failing.out")"
  grep -q "^p000-r00  failed .*key 'phi' = 0.8 could not be prepared" "$work/failing.out" \
    || fail "collect does not give the failed run's reason: $(cat "$work/failing.out")"
  grep -q "^      | .*could not be prepared" "$work/failing.out" \
    || fail "collect does not show the failed run's log tail: $(cat "$work/failing.out")"
  [ "$(grep -c '^p000-r0[01],0,[01],0.01,2,0.80000000000000004,failed,.*could not be prepared' \
       "$work/failing/collected.csv")" -eq 2 ] \
    || fail "collected.csv lacks the failed runs' reasons: $(cat "$work/failing/collected.csv")"
  [ "$(grep -c '^p001-r0[01],1,[01],60,2,0.80000000000000004,done,' "$work/failing/collected.csv")" -eq 2 ] \
    || fail "the runs of the other point did not finish: $(cat "$work/failing/collected.csv")"
  "$app" sweep --output "$work/failing" --quiet
  [ "$(grep -c "starts" "$work"/failing/runs/p000-r00/task.log)" -eq 1 ] \
    || fail "a failed run was started again without --retry-failed"
  "$app" sweep --output "$work/failing" --retry-failed --quiet
  [ "$(grep -c "starts" "$work"/failing/runs/p000-r00/task.log)" -eq 1 ] \
    && [ -s "$work/failing/runs/p000-r00/summary.csv" ] \
    || fail "--retry-failed did not start the failed run afresh"

  # 7. The phase diagram of the merged table.
  if /usr/bin/python3 -c "import matplotlib" 2>/dev/null; then
    /usr/bin/python3 "$here/../scripts/plot_phase_diagram.py" "$work/local" > "$work/plot.out" \
      || fail "plot_phase_diagram.py failed: $(cat "$work/plot.out")"
    [ -s "$work/local/phase_diagram.png" ] || fail "no phase_diagram.png"
    grep -Eq "^aspect_ratio = 2, phi = 0.8: (fluid|DSJ|SJ) " "$work/plot.out" \
      || fail "plot_phase_diagram.py table: $(cat "$work/plot.out")"
    /usr/bin/python3 "$here/../scripts/plot_phase_diagram.py" "$work/failing" > "$work/plot2.out" \
      || fail "plot_phase_diagram.py on a sweep with failed runs"
    grep -q "phi = 0.8: no data (2 failed)" "$work/plot2.out" || fail "failed point: $(cat "$work/plot2.out")"
  else
    echo "note: /usr/bin/python3 lacks matplotlib: phase diagram not drawn"
  fi
  ;;
parallel)
  if ! parallel --version 2>/dev/null | head -1 | grep -q "GNU parallel"; then
    install_packages parallel
  fi
  parallel --version 2>/dev/null | head -1 | grep -q "GNU parallel" || skip "GNU parallel unavailable"
  reference
  # The login file names this machine only (":"), two jobs on it: the ssh path without ssh.
  echo "2/:" > "$work/hosts"
  "$app" sweep --config "$work/study.ini" --output "$work/parallel" --engine parallel \
    --sshloginfile "$work/hosts" --quiet || fail "the parallel sweep failed (exit $?)"
  grep -q "sshloginfile" "$work/parallel/parallel.sh" || fail "parallel.sh lacks the login file"
  "$app" collect "$work/parallel" --quiet > /dev/null || fail "collect of the parallel sweep failed"
  same_as_reference "$work/parallel" "GNU parallel"
  ;;
slurm)
  if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null ||
     ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    install_packages slurmctld slurmd slurm-client munge
  fi
  for tool in slurmctld slurmd sbatch sinfo munged; do
    command -v $tool >/dev/null || skip "$tool unavailable after installing Slurm"
  done
  [ "$(id -u)" -eq 0 ] || skip "a private Slurm with SlurmUser root needs root"
  host=$(hostname -s)
  cpus=$(nproc)
  s=$work/slurm
  mkdir -p "$s/state" "$s/spool" && chmod 755 "$s"
  dd if=/dev/urandom of="$s/munge.key" bs=1024 count=1 status=none && chmod 400 "$s/munge.key"
  munged --force --socket="$s/munge.sock" --key-file="$s/munge.key" --pid-file="$s/munged.pid" \
    --log-file="$s/munged.log" --seed-file="$s/munged.seed" --foreground > "$s/munged.out" 2>&1 &
  daemons+=($!)
  for _ in $(seq 50); do [ -S "$s/munge.sock" ] && break; sleep 0.1; done
  [ -S "$s/munge.sock" ] || skip "munged did not start: $(tail -3 "$s/munged.log" 2>/dev/null)"
  port=$((20000 + RANDOM % 20000))
  cat > "$s/slurm.conf" <<EOF
ClusterName=shearjamtest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$s/munge.sock
StateSaveLocation=$s/state
SlurmdSpoolDir=$s/spool
SlurmctldPidFile=$s/slurmctld.pid
SlurmdPidFile=$s/slurmd.pid
SlurmctldLogFile=$s/slurmctld.log
SlurmdLogFile=$s/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
MpiDefault=none
ReturnToService=2
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  export SLURM_CONF=$s/slurm.conf
  t0=$SECONDS
  slurmctld -D -c > "$s/slurmctld.out" 2>&1 &
  daemons+=($!)
  slurmd -D -N "$host" > "$s/slurmd.out" 2>&1 &
  daemons+=($!)
  up=
  for _ in $(seq 60); do
    if [ "$(sinfo -h -n "$host" -o %t 2>/dev/null)" = idle ]; then up=1; break; fi
    sleep 0.5
  done
  if [ -z "$up" ]; then
    tail -5 "$s/slurmctld.log" "$s/slurmd.log" "$s/slurmctld.out" "$s/slurmd.out" 2>/dev/null
    skip "Slurm did not start (node state: '$(sinfo -h -o %t 2>&1)')"
  fi
  echo "Slurm up in $((SECONDS - t0)) s on $host with $cpus CPUs"
  reference
  timeout 300 "$app" sweep --config "$work/study.ini" --output "$work/slurm-sweep" --engine slurm \
    --time 5 --cpus-per-task 1 --wait > "$work/sbatch.out" 2>&1
  rc=$?
  [ $rc -eq 0 ] || { cat "$work/sbatch.out"; tail -20 "$s/slurmctld.log" "$s/slurmd.log";
                     fail "the Slurm sweep failed (exit $rc)"; }
  grep -q "^#SBATCH --array=0-3$" "$work/slurm-sweep/sweep.sbatch" || fail "sweep.sbatch --array"
  grep -q "^#SBATCH --time=5$" "$work/slurm-sweep/sweep.sbatch" || fail "sweep.sbatch --time"
  grep -q "$app" "$work/slurm-sweep/sweep.sbatch" || fail "sweep.sbatch does not run $app"
  [ "$(ls "$work"/slurm-sweep/logs/slurm-*_*.out | wc -l)" -eq 4 ] || fail "expected 4 array task logs"
  grep -q " on $host at " "$work/slurm-sweep/runs/p000-r00/task.log" || fail "task.log of a Slurm task"
  "$app" collect "$work/slurm-sweep" --quiet > /dev/null || fail "collect of the Slurm sweep failed"
  same_as_reference "$work/slurm-sweep" "Slurm"
  # Submitting the finished sweep again submits nothing.
  "$app" sweep --output "$work/slurm-sweep" --engine slurm > "$work/again.out" 2>&1 \
    || fail "resubmitting: $(cat "$work/again.out")"
  grep -q "nothing to submit" "$work/again.out" || fail "a finished sweep was submitted again"
  ;;
*)
  fail "unknown mode '$mode' (allowed: local, parallel, slurm)"
  ;;
esac
echo "sweep_engines_test $mode: ok"
