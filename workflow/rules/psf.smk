# The PSF of every tile and band (field stars, or a user's model).
# The PSF-matching kernel (Section 2.1 a) is computed where it is used, in classification.


rule psf:
    input:
        unpack(get_psf_inputs),
    output:
        fits="results/{release}/psf/{tile}_{band}.fits",
        info="results/{release}/psf/{tile}_{band}.json",
    params:
        release_dir=get_release_dir_param,
        options=config["psf"],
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

