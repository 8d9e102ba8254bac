#!/bin/bash
# Weak-scaling study of ddem under SLURM: a fixed number of particles per rank (PER_RANK) at
# P = 1, 2, 4, ... ranks up to the whole allocation (nodes x CORES_PER_NODE), through
# scripts/weak_scaling.py --launcher srun. Every run's timings.csv gives the set-up time and
# the peak resident set size per rank (issue 12, "scale out": under ideal weak scaling both stay
# constant as P grows) and the time per particle-step.
#
# Submit from the repository root, after building ddem (Release) with the cluster's MPI:
#
#   sbatch jobs/weak_scaling.slurm
#   sbatch --nodes=8 --export=ALL,CORES_PER_NODE=64,PER_RANK=100000 jobs/weak_scaling.slurm
#   RANKS="1 8 64 512" sbatch --nodes=8 jobs/weak_scaling.slurm    # chosen rank counts
#
# Results: $OUT/weak_scaling.csv (one row per rank count, written after each) and
# $OUT/np<P>_r<k>/ (one ddem output directory per run). The study is resumable: submitting again
# with the same OUT runs only the rank counts that have no row yet (EXTRA_ARGS=--force: all).
# A rank count whose memory estimate (from the smaller runs) does not fit in a node is refused
# with a message in the job's output, and the job exits with status 2.
#
# ----- SITE-SPECIFIC: adapt these to your cluster --------------------------------------------
#SBATCH --job-name=ddem-weak
#SBATCH --nodes=4                  # the largest rank count is nodes x CORES_PER_NODE
#SBATCH --exclusive                # whole nodes: memory and timings undisturbed by other jobs
#SBATCH --time=01:00:00
#SBATCH --output=ddem-weak-%j.out
##SBATCH --account=PLACEHOLDER     # SITE-SPECIFIC: your project account (remove one '#')
##SBATCH --partition=PLACEHOLDER   # SITE-SPECIFIC: a CPU partition (remove one '#')
##SBATCH --constraint=PLACEHOLDER  # SITE-SPECIFIC: one node type for every run, if mixed
# module purge                                   # SITE-SPECIFIC: load the same MPI, HDF5 and
# module load gcc openmpi hdf5-parallel petsc    # PETSc that ddem was built with
# ---------------------------------------------------------------------------------------------
set -euo pipefail
set -o noglob  # EXTRA_ARGS is word-split below

# ----- Parameters (environment variables; the defaults are in effect when unset) ------------
PER_RANK=${PER_RANK:-250000}       # particles per rank
STEPS=${STEPS:-20}                 # time steps per run
REPEATS=${REPEATS:-1}              # runs per rank count (times: the minimum over them)
# Physical cores per node (one rank per core). Default: the cores of the first node, from lscpu
# (hyperthreads are not counted).
CORES_PER_NODE=${CORES_PER_NODE:-$(lscpu -p=SOCKET,CORE | grep -v '^#' | sort -u | wc -l)}
DDEM=${DDEM:-build/ddem}
OUT=${OUT:-out/weak_scaling_slurm_${SLURM_JOB_ID:-manual}}
PYTHON=${PYTHON:-python3}          # needs numpy
# Rank counts, space-separated; default: 1, 2, 4, ... up to and including the whole allocation.
RANKS=${RANKS:-}
# Extra weak_scaling.py options, word-split, e.g. "--force" or "--no-memory-check" or
# "--set time.safety=0.5" (pass it as EXTRA_ARGS=... sbatch, not with --export=).
EXTRA_ARGS=${EXTRA_ARGS:-}
# ---------------------------------------------------------------------------------------------

cd "${SLURM_SUBMIT_DIR:-.}"
[[ -x $DDEM ]] || { echo "error: ddem program '$DDEM' not found or not executable (set DDEM)" >&2; exit 1; }
[[ $CORES_PER_NODE =~ ^[1-9][0-9]*$ ]] || { echo "error: CORES_PER_NODE='$CORES_PER_NODE'" >&2; exit 1; }
ALLOCATED=${SLURM_JOB_NUM_NODES:-1}
MAX_RANKS=$((ALLOCATED * CORES_PER_NODE))
if [[ -z $RANKS ]]; then
  for ((p = 1; p < MAX_RANKS; p *= 2)); do RANKS+="$p "; done
  RANKS+="$MAX_RANKS"
fi
RANK_LIST=""
for p in $RANKS; do
  if ((p > MAX_RANKS)); then
    echo "  skipping $p ranks: the allocation has $MAX_RANKS ($ALLOCATED x $CORES_PER_NODE)" >&2
  else
    RANK_LIST+="${RANK_LIST:+,}$p"
  fi
done
[[ -n $RANK_LIST ]] || { echo "error: no rank count in RANKS='$RANKS' fits the allocation" >&2; exit 1; }

echo "ddem weak scaling: $PER_RANK particles per rank, ranks {$RANK_LIST}, $STEPS steps, $REPEATS repeat(s)"
echo "  job ${SLURM_JOB_ID:-?} on ${SLURM_JOB_NODELIST:-?} ($ALLOCATED nodes x $CORES_PER_NODE cores), output $OUT"

# shellcheck disable=SC2086  # EXTRA_ARGS is word-split on purpose
exec "$PYTHON" scripts/weak_scaling.py --launcher srun --ranks "$RANK_LIST" \
  --ranks-per-node "$CORES_PER_NODE" --per-rank "$PER_RANK" --steps "$STEPS" \
  --repeats "$REPEATS" --ddem "$DDEM" --out "$OUT" $EXTRA_ARGS
