# Defaults of every `snakemake` run of this workflow: Snakemake reads profiles/default next to the
# Snakefile by itself (`--workflow-profile none` switches it off).
#
# - two cores, the size of the machine the timings in the README were measured on;
# - rerun-incomplete: a run stopped with Ctrl-C (or killed, after `snakemake --unlock`) resumes with
#   plain `snakemake -j2`, redoing the jobs that were interrupted (their outputs were never renamed to
#   their final names, see flexstudy.io, so nothing half-written is ever kept).
cores: 2
rerun-incomplete: true
# - the greedy scheduler: the DAG is small (33 jobs by default), the ILP scheduler's solver call in every
#   scheduling round costs more than it gains; the rules' `priority` starts the long jobs first.
scheduler: greedy
