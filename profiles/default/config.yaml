# Local runs. Snakemake loads this profile by itself: it looks for profiles/default next to the
# Snakefile (and in the working directory); `--workflow-profile none` turns it off.
cores: 2
# A run interrupted with Ctrl-C leaves incomplete outputs; rerunning makes them again instead of
# stopping on IncompleteFilesException. (After a kill -9, `snakemake --unlock` first: README.)
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
