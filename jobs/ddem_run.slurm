#!/bin/bash
# A long ddem run under SLURM that survives wall-time limits: it starts the scenario, or
# continues it from its checkpoint when one exists, and resubmits itself when SLURM's warning
# signal stopped it (ddem writes a checkpoint and exits with status 4).
#
#   sbatch --export=ALL,SCENARIO=my_run.yaml jobs/ddem_run.slurm
#   sbatch --export=ALL,SCENARIO=my_run.yaml,OVERWRITE=1 jobs/ddem_run.slurm  # replace OUT's run
#
# SLURM sends SIGUSR1 to every task 300 s before the limit (--signal below); ddem finishes the
# step, checkpoints at the next one and stops. Choose the lead time longer than one checkpoint
# write. The rank count may differ between the parts of the run.
#
# ----- SITE-SPECIFIC: adapt these to your cluster --------------------------------------------
#SBATCH --job-name=ddem-run
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=32
#SBATCH --time=12:00:00
#SBATCH --signal=USR1@300
#SBATCH --output=ddem-run-%j.out
##SBATCH --account=PLACEHOLDER     # SITE-SPECIFIC: your project account (remove one '#')
##SBATCH --partition=PLACEHOLDER   # SITE-SPECIFIC: a CPU partition (remove one '#')
# module purge                                   # SITE-SPECIFIC: load the same MPI, HDF5 and
# module load gcc openmpi hdf5-parallel petsc    # PETSc that ddem was built with
# ---------------------------------------------------------------------------------------------
set -uo pipefail

SCENARIO=${SCENARIO:?set SCENARIO=path/to/scenario.yaml}
OUT=${OUT:-ddem-out-$(basename "$SCENARIO" .yaml)}   # the run's output directory
DDEM=${DDEM:-build/ddem}
CHECKPOINT="$OUT/checkpoint.h5"

# Continue only the directory's own run: its checkpoint beside the scenario.resolved.yaml
# that ddem wrote there (ddem itself refuses a checkpoint of another run, or one with nothing
# left to run, with status 2 and changes nothing). Otherwise start afresh: ddem refuses (status
# 2) a directory holding another run's files unless OVERWRITE=1 (--overwrite removes those
# files, only the ones ddem writes), and a directory in use by a running job.
if [ -f "$CHECKPOINT" ] && [ -f "$OUT/scenario.resolved.yaml" ]; then
  echo "ddem_run: continuing from $CHECKPOINT"
  srun "$DDEM" run --restart "$CHECKPOINT" --quiet
else
  echo "ddem_run: starting $SCENARIO"
  srun "$DDEM" run "$SCENARIO" --set "output.directory=$OUT" ${OVERWRITE:+--overwrite} --quiet
fi
status=$?
if [ "$status" -eq 4 ]; then
  echo "ddem_run: stopped before the wall-time limit with a checkpoint; resubmitting"
  sbatch --export=ALL,SCENARIO="$SCENARIO",OUT="$OUT",DDEM="$DDEM" "$0"
  exit 0
fi
exit "$status"
