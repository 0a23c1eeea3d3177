# Settings of the cohort workflow (paths relative to the folder snakemake runs in).
# The BIDS dataset, e.g. the synthetic one of `ventrack phantom --bids synthetic`.
bids_root: "synthetic"
# The derivatives folder ventrack writes (only under output/sub-<label>/ and output/group/).
output: "derivatives/ventrack"
# The ventrack binary.
ventrack: "ventrack"
# The scenario template (relative to workflow/); "" for ventrack's defaults.
scenario: "config/scenario.toml"
# The image suffix tracked.
suffix: "T1w"
# Subjects to run (labels); empty: every sub-<label> folder of bids_root.
participants: []
# Per subject job.
threads: 1
mem_mb: 4000
