# The PSF of every tile and band (field stars, or a user's model) and the matching kernel.


rule psf:
    input:
        unpack(get_psf_inputs),
    output:
        fits="results/{release}/psf/{tile}_{band}.fits",
        info="results/{release}/psf/{tile}_{band}.json",
    params:
        release_dir=get_release_dir_param,
        options=config.get("psf", {}),
    log:
        "logs/{release}/psf/{tile}_{band}.log",
    benchmark:
        "benchmarks/{release}/psf/{tile}_{band}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    group:
        "tile"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/psf.py"


rule match:
    input:
        unpack(get_tile_psfs),
    output:
        fits="results/{release}/match/{tile}.fits",
        info="results/{release}/match/{tile}.json",
    log:
        "logs/{release}/match/{tile}.log",
    benchmark:
        "benchmarks/{release}/match/{tile}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    group:
        "tile"
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/match.py"
