#!/bin/bash
# Strong-scaling study of ddem under SLURM: one scenario at 1, 2, 4, 8 and 16 nodes, every core
# an MPI rank, REPEATS runs each, all inside one 16-node allocation. Afterwards
# scripts/strong_scaling.py --collect builds scaling.csv and scaling.png from the runs.
#
# Submit from the repository root, after building ddem (Release) with the cluster's MPI:
#
#   sbatch jobs/strong_scaling.slurm
#   sbatch --export=ALL,CORES_PER_NODE=64,REPEATS=5 jobs/strong_scaling.slurm
#   sbatch --nodes=4 --export=ALL,NODES="1 2 4" jobs/strong_scaling.slurm   # smaller study
#
# Results: $OUT/np<ranks>_r<k>/ (one ddem output directory per run, with timings.csv),
# $OUT/runs.log (one line per run) and $OUT/scaling.csv, $OUT/scaling.png.
# Re-aggregate or re-plot later with
#   python3 scripts/strong_scaling.py --collect $OUT
#   python3 scripts/strong_scaling.py --from-csv $OUT/scaling.csv
#
# ----- SITE-SPECIFIC: adapt these to your cluster --------------------------------------------
#SBATCH --job-name=ddem-scaling
#SBATCH --nodes=16                 # the largest node count in NODES
#SBATCH --exclusive                # whole nodes: no other job disturbs the timings
#SBATCH --time=01:00:00
#SBATCH --output=ddem-scaling-%j.out
##SBATCH --account=PLACEHOLDER     # SITE-SPECIFIC: your project account (remove one '#')
##SBATCH --partition=PLACEHOLDER   # SITE-SPECIFIC: a CPU partition (remove one '#')
##SBATCH --constraint=PLACEHOLDER  # SITE-SPECIFIC: one node type for every run, if mixed
# module purge                                   # SITE-SPECIFIC: load the same MPI, HDF5 and
# module load gcc openmpi hdf5-parallel petsc    # PETSc that ddem was built with
# ---------------------------------------------------------------------------------------------
set -euo pipefail
set -o noglob  # DDEM_ARGS is word-split below; "[120,120,120]" must not be a glob

# ----- Parameters (environment variables; the defaults are in effect when unset) ------------
SCENARIO=${SCENARIO:-examples/scaling/lattice_216k.yaml}
# Physical cores per node (one rank per core). Default: the cores of the first node, from lscpu
# (hyperthreads are not counted). Set it explicitly if your nodes differ or you want fewer.
CORES_PER_NODE=${CORES_PER_NODE:-$(lscpu -p=SOCKET,CORE | grep -v '^#' | sort -u | wc -l)}
REPEATS=${REPEATS:-3}
DDEM=${DDEM:-build/ddem}
NODES=${NODES:-1 2 4 8 16}          # node counts, smallest first
OUT=${OUT:-out/strong_scaling_slurm_${SLURM_JOB_ID:-manual}}
PYTHON=${PYTHON:-python3}           # needs python3-matplotlib for the plot (the CSV is written anyway)
# Extra ddem options for every run, word-split, e.g. a longer run on many nodes, where the
# default ~300 steps of the 216k lattice take well under a second:
#   DDEM_ARGS="--set time.end=1.4e-4"   or a larger lattice:
#   DDEM_ARGS="--set specimen.lattice.counts=[120,120,120]"   (pass it as DDEM_ARGS=... sbatch,
#   not with --export=, which splits at commas)
DDEM_ARGS=${DDEM_ARGS:-}
# ---------------------------------------------------------------------------------------------

cd "${SLURM_SUBMIT_DIR:-.}"
[[ -x $DDEM ]] || { echo "error: ddem program '$DDEM' not found or not executable (set DDEM)" >&2; exit 1; }
[[ -f $SCENARIO ]] || { echo "error: scenario '$SCENARIO' not found (set SCENARIO)" >&2; exit 1; }
[[ $CORES_PER_NODE =~ ^[1-9][0-9]*$ ]] || { echo "error: CORES_PER_NODE='$CORES_PER_NODE'" >&2; exit 1; }
[[ $REPEATS =~ ^[1-9][0-9]*$ ]] || { echo "error: REPEATS='$REPEATS'" >&2; exit 1; }
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
ALLOCATED=${SLURM_JOB_NUM_NODES:-1}
LOG=$OUT/runs.log

echo "ddem strong scaling: $SCENARIO, nodes {$NODES} x $CORES_PER_NODE ranks, $REPEATS repeats"
echo "  job ${SLURM_JOB_ID:-?} on ${SLURM_JOB_NODELIST:-?} ($ALLOCATED nodes), output $OUT"
{ echo "# $(date -Is) job ${SLURM_JOB_ID:-?} nodes ${SLURM_JOB_NODELIST:-?}"
  echo "# scenario $SCENARIO, cores/node $CORES_PER_NODE, ddem $DDEM, args: $DDEM_ARGS"; } >> "$LOG"

RUN_NODES=()
for n in $NODES; do
  if ((n > ALLOCATED)); then
    echo "  skipping $n nodes: the allocation has only $ALLOCATED" >&2
  else
    RUN_NODES+=("$n")
  fi
done

failed=0
# Repeats outermost, so that a slow phase of the machine spreads over all node counts.
for ((k = 1; k <= REPEATS; k++)); do
  for n in "${RUN_NODES[@]}"; do
    np=$((n * CORES_PER_NODE))
    dir=$OUT/np${np}_r${k}
    rm -f "$dir/timings.csv"
    echo "  [$(date +%T)] $n node(s), $np ranks, repeat $k"
    # shellcheck disable=SC2086  # DDEM_ARGS is word-split on purpose
    if srun --nodes="$n" --ntasks="$np" --ntasks-per-node="$CORES_PER_NODE" --cpu-bind=cores \
        --kill-on-bad-exit=1 \
        "$DDEM" run "$SCENARIO" --quiet --set output.directory="$dir" $DDEM_ARGS; then
      echo "np=$np nodes=$n repeat=$k ok $(tail -n 1 "$dir/timings.csv" 2>/dev/null)" >> "$LOG"
    else
      rc=$?
      echo "  run failed (exit status $rc): $dir" >&2
      echo "np=$np nodes=$n repeat=$k FAILED rc=$rc" >> "$LOG"
      failed=$((failed + 1))
    fi
  done
done

# Aggregate: scaling.csv and scaling.png from every np<N>_r<k>/timings.csv in $OUT.
status=0
"$PYTHON" scripts/strong_scaling.py --collect "$OUT" || status=$?
if ((failed > 0)); then
  echo "warning: $failed run(s) failed; see $LOG" >&2
  status=1
fi
exit "$status"
