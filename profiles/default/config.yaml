# Local runs: `snakemake --profile profiles/default` (the same as the plain defaults).
cores: 2
rerun-incomplete: true
printshellcmds: true
keep-going: false
