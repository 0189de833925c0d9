# Local runs: `snakemake --profile profiles/default` (the same as the plain defaults).
cores: 2
rerun-incomplete: true
printshellcmds: false              # every rule runs a script: the command would print as "None"
keep-going: false
