# Read automatically with the top-level Snakefile (snakemake -j2 still sets the cores).
printshellcmds: true
show-failed-logs: true
