# SLURM profile for the cohort workflow (Snakemake >= 8 with snakemake-executor-plugin-slurm):
#   snakemake --snakefile workflow/Snakefile --workflow-profile workflow/profiles/slurm
# Each subject is one SLURM job with the threads and memory its rule declares; set the
# partition and account of your cluster here.
executor: slurm
jobs: 50
keep-going: true
latency-wait: 60
default-resources:
  slurm_partition: "normal"
  runtime: 60
